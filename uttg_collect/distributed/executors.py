"""datatrove's executors for per-episode work, and a launcher-side progress bar over all tasks.

Local: ``LocalPipelineExecutor`` (processes, ``workers`` at a time; completed tasks skipped on a re-run).
SLURM: ``SlurmPipelineExecutor`` (a job array; the call returns once it is submitted).
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from typing import Any

from uttg_collect.errors import UttgError
from uttg_collect.settings.engine import EngineSettings


class SubmitError(UttgError, RuntimeError):
    """The SLURM job could not be submitted (no ``sbatch`` here, or it refused the job)."""


def submit(executor: Any) -> None:
    """``executor.run()`` for SLURM, with the reason on one line when ``sbatch`` is missing or fails."""
    import subprocess

    try:
        executor.run()
    except FileNotFoundError as err:
        raise SubmitError(
            f"--engine.executor slurm: {err.filename or 'sbatch'} not found; run the command on a SLURM login node "
            f"(the job script is in {executor.logging_dir.path})"
        ) from err
    except subprocess.CalledProcessError as err:
        raise SubmitError(f"--engine.executor slurm: sbatch failed (exit {err.returncode}): {err.output!r}") from err


def make_executor(
    pipeline: list,
    tasks: int,
    engine: EngineSettings,
    logging_dir: Path,
    depends: Any = None,
    skip_completed: bool = True,
    in_worker: bool = False,
):
    """datatrove's executor for ``pipeline`` on ``engine`` (see module docstring); ``in_worker``: locally, run
    even a single task in a worker process, not in this one."""
    if engine.executor == "slurm":
        from datatrove.executor import SlurmPipelineExecutor

        slurm = engine.slurm
        return SlurmPipelineExecutor(
            pipeline=pipeline,
            tasks=tasks,
            workers=engine.parallel,
            time=slurm.time,
            partition=str(slurm.partition),
            cpus_per_task=slurm.cpus_per_task,
            mem_per_cpu_gb=slurm.mem_per_cpu_gb,
            qos=slurm.qos,
            job_name=slurm.job_name,
            venv_path=slurm.venv_path or str(Path(sys.prefix) / "bin" / "activate"),
            env_command=slurm.env_command,
            logging_dir=str(logging_dir),
            depends=depends,
            skip_completed=skip_completed,
        )
    from datatrove.executor import LocalPipelineExecutor

    workers = min(engine.parallel, tasks)
    if in_worker and workers == 1:
        workers = 2  # datatrove runs 1 worker in the calling process; with 2 it uses its pool (one idles)
    return LocalPipelineExecutor(
        pipeline=pipeline,
        tasks=tasks,
        workers=workers,
        logging_dir=str(logging_dir),
        depends=depends,
        skip_completed=skip_completed,
    )


def run_with_progress(executor: Any, total: int, count: Any, desc: str, progress: bool) -> None:
    """``executor.run()`` in a thread; a tqdm bar of ``count()`` (work done by all tasks) meanwhile."""
    from tqdm import tqdm

    errors: list[BaseException] = []

    def target() -> None:
        try:
            executor.run()
        except BaseException as err:  # noqa: BLE001 - raised again in the launcher's thread
            errors.append(err)

    thread = threading.Thread(target=target, name="datatrove", daemon=True)
    thread.start()
    with tqdm(total=total, desc=desc, unit="episode", disable=not progress, dynamic_ncols=True) as bar:
        while thread.is_alive():
            thread.join(timeout=0.5)
            bar.update(min(count(), total) - bar.n)
        bar.update(min(count(), total) - bar.n)
    if errors:
        raise errors[0]
