"""Work done per task, counted in small files the launcher sums (tasks may be processes or cluster nodes)."""

from __future__ import annotations

from pathlib import Path

PROGRESS_DIR = "progress"


def write_progress(work_dir: str | Path, rank: int, done: int) -> None:
    from uttg_collect.dataset.episode_store import write_atomic

    write_atomic(Path(work_dir) / PROGRESS_DIR / f"{rank:05d}", str(done).encode())


def progress_total(work_dir: str | Path) -> int:
    total = 0
    for path in (Path(work_dir) / PROGRESS_DIR).glob("[0-9]*"):
        try:
            total += int(path.read_text() or 0)
        except (OSError, ValueError):
            continue
    return total
