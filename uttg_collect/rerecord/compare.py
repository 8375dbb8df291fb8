"""Frame-for-frame equality of two datasets: the check that sharding changes nothing.

Compared: every column of the frames (``data/``; videos are not decoded), the episode metadata except where
the files are (``data/``, ``videos/``, ``meta/episodes/`` chunk and file indices, video timestamps), the tasks,
and the UTTG records (JSON and arrays) except what measures the computer, not the recording: ``timing``
(wall time, real-time factor) and ``rerecord.shard`` (which task recorded the episode). One tolerance: the
quantiles of the ``index`` and ``episode_index`` columns (``stats/index/q*``, ``stats/episode_index/q*``) may differ in the last bit, because LeRobot's
``aggregate_datasets`` shifts a shard's quantiles by the episode's offset instead of computing them again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: UTTG record keys that differ between runs of the same recording (wall time, the task that recorded it)
VOLATILE = ("timing",)
LOCATION_PREFIXES = ("data/", "videos/", "meta/episodes/")
#: episode statistics shifted by the merge (float rounding, see module docstring)
SHIFTED_STATS = ("stats/index/", "stats/episode_index/")


def _table(root: Path, folder: str) -> Any:
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((root / folder).rglob("*.parquet"))
    return pa.concat_tables([pq.read_table(f) for f in files]) if files else None


def _frames(root: Path) -> dict[str, np.ndarray]:
    table = _table(root, "data")
    if table is None:
        return {}
    order = np.argsort(np.asarray(table.column("index").to_numpy()), kind="stable")
    return {name: np.asarray(table.column(name).to_pylist(), dtype=object)[order] for name in table.column_names}


def _episodes(root: Path) -> list[dict[str, Any]]:
    table = _table(root, "meta/episodes")
    rows = sorted(table.to_pylist(), key=lambda r: r["episode_index"]) if table is not None else []
    return [{k: v for k, v in r.items() if not k.startswith(LOCATION_PREFIXES)} for r in rows]


def _same(a: Any, b: Any, key: str = "") -> bool:
    if key.startswith(SHIFTED_STATS) and a is not None and b is not None:
        return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=0))
    try:
        return bool(np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)))
    except ValueError:  # ragged
        return a == b


def _record_json(root: Path, index: int) -> dict[str, Any]:
    from uttg_collect.dataset.episode_store import episode_paths, read_json

    meta = read_json(episode_paths(root, index)[0])
    for key in VOLATILE:
        meta.pop(key, None)
    (meta.get("rerecord") or {}).pop("shard", None)
    return meta


def compare_datasets(a: str | Path, b: str | Path) -> list[str]:
    """The differences between datasets ``a`` and ``b`` (empty: equal frame for frame)."""
    from uttg_collect.dataset.episode_store import episode_paths, list_episode_records

    a, b = Path(a), Path(b)
    out: list[str] = []
    fa, fb = _frames(a), _frames(b)
    if sorted(fa) != sorted(fb):
        out.append(f"frame columns differ: {sorted(fa)} vs {sorted(fb)}")
    for name in sorted(set(fa) & set(fb)):
        if len(fa[name]) != len(fb[name]):
            out.append(f"{name}: {len(fa[name])} vs {len(fb[name])} frames")
            continue
        x, y = (
            np.stack(list(fa[name])) if len(fa[name]) else fa[name],
            np.stack(list(fb[name])) if len(fb[name]) else fb[name],
        )
        if not np.array_equal(x, y):
            rows = np.nonzero(np.any((x != y).reshape(len(x), -1), axis=1))[0]
            out.append(f"{name}: {len(rows)} frame(s) differ, first at index {int(rows[0])}")
    ea, eb = _episodes(a), _episodes(b)
    if len(ea) != len(eb):
        out.append(f"{len(ea)} vs {len(eb)} episodes")
    for ra, rb in zip(ea, eb, strict=False):
        keys = sorted(k for k in set(ra) | set(rb) if not _same(ra.get(k), rb.get(k), k))
        if keys:
            out.append(f"episode {ra.get('episode_index')}: metadata differs in {keys}")
    ia, ib = list_episode_records(a), list_episode_records(b)
    if ia != ib:
        out.append(f"UTTG records {ia} vs {ib}")
    for index in sorted(set(ia) & set(ib)):
        ma, mb = _record_json(a, index), _record_json(b, index)
        keys = sorted(k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k))
        if keys:
            out.append(f"UTTG record {index}: differs in {keys}")
        with np.load(episode_paths(a, index)[1]) as za, np.load(episode_paths(b, index)[1]) as zb:
            bad = sorted(
                k
                for k in set(za.files) | set(zb.files)
                if k not in za.files
                or k not in zb.files
                or not np.array_equal(za[k], zb[k], equal_nan=za[k].dtype.kind == "f")
            )
            if bad:
                out.append(f"UTTG record {index}: arrays differ: {bad}")
    return out
