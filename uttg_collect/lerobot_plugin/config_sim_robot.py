"""Fields shared by ``--robot.type=uttg_sim_aloha`` and ``uttg_sim_franka`` (the MuJoCo envs as LeRobot robots).

The Robot API has no time step, so the robot takes it from ``fps``: every ``send_action`` advances the
simulation by exactly ``1/fps`` simulated seconds, whatever the wall clock did. Set it to the loop's rate:
``--dataset.fps`` (lerobot-record, default 30), ``--fps`` (lerobot-teleoperate, default 60) or the dataset's
fps (lerobot-replay). Inside each step the command moves linearly from the previous action to the new one at
``rate_out`` sub-ticks, as a servo fed at the output rate would.

Episode ``k`` starts from the scene drawn from seed ``seed + k`` (the same rule as ``uttg-record``);
``connect()`` resets to episode ``episode``'s scene, which is what lerobot-replay (it has no reset) needs:
``lerobot-replay --dataset.episode=3 --robot.episode=3``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.cameras.configs import CameraConfig
from lerobot.robots.config import RobotConfig


@dataclass(kw_only=True)
class UttgSimRobotConfig(RobotConfig):
    #: simulated seconds per send_action = 1/fps; set it to the loop's fps (--dataset.fps / --fps)
    fps: int = 30
    #: command sub-ticks per simulated second inside each step (the servo rate the sim is fed at) [Hz]
    rate_out: float = 200.0
    #: cameras rendered into the observation (type uttg_mujoco); key = observation.images.<key>
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    #: scene seed of episode 0; episode k uses seed + k
    seed: int = 0
    #: episode whose scene connect() starts from (lerobot-replay --dataset.episode=N needs --robot.episode=N)
    episode: int = 0
    #: reset the scene when lerobot-record announces "Recording episode N" (its only episode-start signal)
    reset_per_episode: bool = True
    #: take the initial scenes from a dataset recorded by uttg-record (its stored per-episode scenes)
    scene_from: str | None = None
    #: suffix of every joint's action and observation key: "" (uttg-record's datasets, lerobot/aloha_sim_*) or
    #: ".pos" (LeRobot's arms; lerobot-rollout gives a policy only the ".pos" joint features)
    joint_suffix: str = ""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.fps <= 0 or self.rate_out <= 0:
            raise ValueError(f"--robot.fps and --robot.rate_out must be > 0, got {self.fps} and {self.rate_out}")
        if self.joint_suffix not in ("", ".pos"):
            raise ValueError(f"--robot.joint_suffix must be '' or '.pos', got {self.joint_suffix!r}")
        if self.episode < 0:
            raise ValueError(f"--robot.episode must be >= 0, got {self.episode}")
