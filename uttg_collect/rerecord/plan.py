"""What a re-record run does, fully resolved: a plain, picklable value every task receives unchanged.

The source episodes are split into ``tasks`` contiguous blocks (task ``r`` gets block ``r``), so the shards,
merged in task order, keep the source order; each new episode's scene seed is ``seed + source index``, so an
episode is recorded the same whichever task, worker or machine records it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uttg_collect.settings.generator import GeneratorSettings
from uttg_collect.settings.ik import IKSettings


@dataclass(frozen=True)
class InputSpec:
    """Where the operator input comes from: an ``.npz`` stream, or a LeRobot dataset (``repo_id`` [+ ``root``])."""

    path: str | None = None
    repo_id: str | None = None
    root: str | None = None
    #: re-sample the input as a device polled at this rate [Hz]; None: the samples as recorded
    rate_hz: float | None = None
    #: the robot the joint input was recorded on: its FK -> TCP poses -> the target's IK (None: joints as they are)
    source_robot: str | None = None

    def describe(self) -> dict:
        if self.path:
            return {"kind": "npz", "path": str(self.path)}
        return {"kind": "lerobot", "repo_id": self.repo_id, "root": self.root}


@dataclass(frozen=True)
class RerecordPlan:
    input: InputSpec
    robot: str
    env: str
    fps: int
    task: str
    repo_id: str
    #: the merged dataset
    root: str
    #: shards, engine logs and completion markers
    work_dir: str
    #: source episode indices to re-record, in order
    episodes: tuple[int, ...]
    tasks: int = 1
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    ik: IKSettings = field(default_factory=IKSettings)
    cameras: tuple[str, ...] = ()
    width: int = 640
    height: int = 480
    geom_groups: tuple[int, ...] | None = None
    video: bool = True
    vcodec: str = "h264"
    vpreset: str | None = "veryfast"
    seed: int = 0
    #: episode length cap [s] (an input stream that ends ends the episode earlier)
    episode_time_s: float = 20.0

    def __post_init__(self) -> None:
        if self.tasks < 1:
            raise ValueError(f"tasks must be >= 1, got {self.tasks}")

    def shard(self, rank: int) -> tuple[int, ...]:
        """Source episodes of task ``rank`` (contiguous; sizes differ by at most one)."""
        n = len(self.episodes)
        return self.episodes[rank * n // self.tasks : (rank + 1) * n // self.tasks]

    def shard_root(self, rank: int) -> Path:
        return Path(self.work_dir) / "shards" / f"shard_{rank:05d}"

    def seed_of(self, source_index: int) -> int:
        return self.seed + source_index

    @property
    def recorded_cameras(self) -> tuple[str, ...]:
        """The cameras rendered into the dataset (none when video is off: no rendering cost at all)."""
        return self.cameras if self.video else ()
