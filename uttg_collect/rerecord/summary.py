"""The end-of-run summary: per task (episodes done / flagged / failed, time), then the flagged and failed."""

from __future__ import annotations

from uttg_collect.rerecord.engine import RunResult
from uttg_collect.rerecord.plan import RerecordPlan


def summary_lines(plan: RerecordPlan, result: RunResult) -> tuple[list[str], int]:
    """The lines to print and the exit code (1 when some source episode could not be re-recorded)."""
    lines = ["", f"{'task':>5} {'episodes':>9} {'done':>5} {'flagged':>8} {'failed':>7} {'time [s]':>9}"]
    done = flagged = failed = 0
    for shard in result.shards:
        d = sum(1 for r in shard.rows if not r.failed)
        f = sum(1 for r in shard.rows if not r.failed and r.flags)
        x = sum(1 for r in shard.rows if r.failed)
        done, flagged, failed = done + d, flagged + f, failed + x
        lines.append(f"{shard.rank:>5} {len(shard.rows):>9} {d:>5} {f:>8} {x:>7} {shard.wall_s:>9.1f}")
    lines.append(f"{'all':>5} {len(plan.episodes):>9} {done:>5} {flagged:>8} {failed:>7}")
    new_index = 0
    for shard in result.shards:
        for row in shard.rows:
            if row.failed:
                lines.append(f"  source episode {row.source_index}: FAILED: {row.error}")
                continue
            if row.flags:
                lines.append(f"  episode {new_index} (source {row.source_index}): flagged: {'; '.join(row.flags)}")
            new_index += 1
    if result.root is not None:
        state = "merged" if result.merged_now else "merged before (nothing left to do)"
        lines.append(f"Dataset: {result.root.resolve()} ({done} episode(s), {state})")
        lines.append(
            f"  load it with LeRobotDataset({plan.repo_id!r}, root={str(result.root.resolve())!r}, "
            "video_backend='pyav'); provenance in meta/uttg/rerecord.json"
        )
    return lines, 1 if failed else 0


def print_summary(plan: RerecordPlan, result: RunResult) -> int:
    lines, code = summary_lines(plan, result)
    print("\n".join(lines))
    return code
