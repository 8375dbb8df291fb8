"""Warm worker processes: the heavy imports done once, in datatrove's forkserver, before it forks the workers.

Every worker needs LeRobot's dataset code (torch, ``datasets``: ~5 s of imports), MuJoCo and the pipeline.
Imported in each worker that is the same wall time (in parallel), but the launcher also needs LeRobot for the
merge, and that import would come after the workers: serial time that caps the speed-up. So the forkserver
(one single-threaded process: forking it is safe) is started first thing and imports them while the launcher
imports LeRobot in a thread and reads its input, at the same time on two cores; every worker starts with them
loaded. The launcher's thread is joined before datatrove forks anything from the launcher (its ``Manager``).
"""

from __future__ import annotations

import importlib
import threading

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
#: what the launcher needs after the tasks (the merge, the load check)
LAUNCHER_MODULES = ("lerobot.datasets.aggregate", "lerobot.datasets.lerobot_dataset")


def preload_in_forkserver(modules: tuple[str, ...] = WORKER_MODULES) -> None:
    """Start datatrove's (``multiprocess``) forkserver now, importing ``modules``: the workers it forks later
    start with them (a no-op when it runs already)."""
    from multiprocess import forkserver

    forkserver.set_forkserver_preload(list(modules))
    forkserver.ensure_running()


def import_in_background(modules: tuple[str, ...] = LAUNCHER_MODULES) -> threading.Thread:
    def target() -> None:
        for name in modules:
            importlib.import_module(name)

    thread = threading.Thread(target=target, name="warm-imports", daemon=True)
    thread.start()
    return thread
