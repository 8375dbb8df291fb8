"""Warm worker processes: the heavy imports done once, in datatrove's forkserver, before it forks the workers.

Every worker needs LeRobot's dataset code (torch, ``datasets``: ~5 s of imports), MuJoCo and the pipeline.
The forkserver (one single-threaded process: forking it is safe) is started first thing and imports them
while the launcher reads its input; every worker, the merge's included, then starts with them loaded, and the
launcher itself never imports LeRobot (with one worker everything runs in the launcher instead).
"""

from __future__ import annotations

#: what a worker imports anyway (``uttg_collect.envs`` first: the headless GL backend before MuJoCo)
WORKER_MODULES = (
    "uttg_collect.envs",
    "lerobot.datasets.lerobot_dataset",
    "lerobot.datasets.aggregate",
    "uttg_collect.dataset.writer",
    "uttg_collect.dataset.streaming",
    "uttg_collect.pipeline.episode_loop",
    "uttg_collect.pipeline.rig",
    "uttg_collect.replay.dataset_report",
)


def preload_in_forkserver(modules: tuple[str, ...] = WORKER_MODULES) -> None:
    """Start datatrove's (``multiprocess``) forkserver now, importing ``modules``: the workers it forks later
    start with them (a no-op when it runs already)."""
    from multiprocess import forkserver

    forkserver.set_forkserver_preload(list(modules))
    forkserver.ensure_running()
