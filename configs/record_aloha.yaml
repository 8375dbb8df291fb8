# uttg-record preset: ALOHA transfer cube in MuJoCo, scripted virtual operator (no hardware needed).
#   uv run uttg-record --config configs/record_aloha.yaml [--flag value ...]   (flags override this file)
robot: aloha
env: aloha_transfer_cube
source:
  type: scripted          # scripted | replay | pose_stream | leader
  rate_hz: 25.0           # operator input rate (20-30 Hz like a hand tracker)
  latency_ms: 0.0
  noise:                  # human-like imperfection; all zero = ideal operator
    drift_mm: 2.0
    drift_tau_s: 0.4
    tremor_mm: 0.3
    rotation_deg: 1.0
    timing_jitter_ms: 3.0
    pace_jitter: 0.15
generator:                # the trajectory generator (--generator.*)
  mode: smooth            # smooth | fast | precise | rapid
  predict: true           # Kalman predictor (the +kf methods)
  rate_out: 200.0         # joint command (servo) rate [Hz]
  watchdog_s: 0.5         # no input for this long: the command comes to rest [s]
clock: auto               # sim for scripted/replay, wall for live sources
dataset:
  repo_id: local/uttg_aloha_transfer_cube
  num_episodes: 10
  episode_time_s: 20.0     # cap: scripted/replay episodes end when the operator is done
  fps: 50                 # dataset frame rate, independent of input/output rates
  video: true
  vcodec: h264            # or libsvtav1 (LeRobot's default) with vpreset: null
  vpreset: veryfast
  push_to_hub: false
sim:
  cameras: [top]          # observation.images.top, like lerobot/aloha_sim_* datasets
  width: 640
  height: 480
  seed: 0                 # episode i uses scene seed seed + i
