# uttg-record preset: Franka Panda pick-and-lift in MuJoCo, scripted virtual operator.
#   uv run uttg-record --config configs/record_franka.yaml [--flag value ...]
robot: franka
env: franka_pick_cube
source:
  type: scripted
  rate_hz: 25.0
  noise:
    drift_mm: 2.0
    tremor_mm: 0.3
    rotation_deg: 1.0
    timing_jitter_ms: 3.0
    pace_jitter: 0.15
generator:                # the trajectory generator (--generator.*)
  mode: smooth
  predict: true
  rate_out: 200.0
dataset:
  repo_id: local/uttg_franka_pick_cube
  num_episodes: 10
  episode_time_s: 15.0
  fps: 30
sim:
  cameras: [front, wrist]
  width: 320
  height: 240
  seed: 0
  geom_groups: [0, 1, 3]  # draw the Panda's coarse meshes: ~2.5x faster rendering on a CPU
