"""``--engine.*`` (``uttg-rerecord``) / ``--workers`` ... (``uttg-evaluate dataset``): where the tasks run.

datatrove's executors: ``local`` runs the tasks as processes on this machine (``workers`` at a time),
``slurm`` submits them as a SLURM job array (``slurm.*``: partition, time limit, resources per task).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from uttg_collect.errors import ConfigError

EXECUTORS = ("local", "slurm")


class EngineSettingsError(ConfigError):
    """An ``engine.*`` setting that cannot work."""


@dataclass
class SlurmSettings:
    #: SLURM partition of the job array
    partition: str | None = None
    #: time limit of one task (sbatch --time)
    time: str = "02:00:00"
    cpus_per_task: int = 1
    mem_per_cpu_gb: int = 4
    qos: str = "normal"
    job_name: str = "uttg-rerecord"
    #: the virtualenv's activate script on the nodes (default: this one's bin/activate)
    venv_path: str | None = None
    #: shell command run before each task on a node (modules, conda ...)
    env_command: str | None = None


@dataclass
class EngineSettings:
    #: local (processes on this machine) | slurm (a SLURM job array)
    executor: str = "local"
    #: tasks running at the same time; default: local 1 (in this process), slurm -1 (as many as SLURM gives)
    workers: int | None = None
    #: shards the episodes are split into (one task each); default: workers (local), episodes / 4 (slurm)
    tasks: int | None = None
    slurm: SlurmSettings = field(default_factory=SlurmSettings)

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise EngineSettingsError(f"--engine.executor must be one of {', '.join(EXECUTORS)}, got {self.executor!r}")
        w = self.workers
        if w is not None and (
            isinstance(w, bool) or not isinstance(w, int) or not (w >= 1 or (self.executor == "slurm" and w == -1))
        ):
            raise EngineSettingsError(f"--engine.workers must be an integer >= 1, got {w!r}")
        if self.tasks is not None and (
            isinstance(self.tasks, bool) or not isinstance(self.tasks, int) or self.tasks < 1
        ):
            raise EngineSettingsError(f"--engine.tasks must be an integer >= 1, got {self.tasks!r}")
        if self.executor == "slurm" and not self.slurm.partition:
            raise EngineSettingsError("--engine.executor slurm needs --engine.slurm.partition NAME")

    @property
    def parallel(self) -> int:
        """Tasks at the same time (``workers`` or its default; -1: no limit)."""
        if self.workers is not None:
            return self.workers
        return 1 if self.executor == "local" else -1

    def task_count(self, items: int) -> int:
        """The tasks for ``items`` episodes: never more than there are episodes."""
        if self.tasks is not None:
            wanted = self.tasks
        elif self.executor == "local":
            wanted = self.parallel
        else:
            wanted = -(-items // 4)
        return max(1, min(wanted, items))
