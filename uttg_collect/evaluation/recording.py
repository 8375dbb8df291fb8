"""Load a recorded operator stream (``.npz``) and split it into episodes.

Format (that of the shared ALOHA dev recordings): ``timestamp`` (N,) seconds, ``action`` (N, J) joint
targets, optional ``episode_index`` (N,). Missing stamps can be given as a rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uttg_collect.errors import UttgError


class RecordingError(UttgError, ValueError):
    """A recording file that cannot be used as an input stream."""


@dataclass(frozen=True)
class Episode:
    index: int  # the episode's id in the file
    times: np.ndarray  # (N,) seconds
    values: np.ndarray  # (N, J)


def load_joint_stream(path: str | Path, input_rate: float | None = None) -> list[Episode]:
    """Episodes of a joint-target recording, in file order."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"input file {path} does not exist")
    try:
        data = np.load(path)
    except (OSError, ValueError) as err:
        raise RecordingError(f"{path} is not a readable .npz file: {err}") from err
    if "action" not in data:
        raise RecordingError(
            f"{path} has no 'action' array (keys: {sorted(data.files)}); a joint stream needs "
            "'action' (N, J) and 'timestamp' (N,)"
        )
    values = np.asarray(data["action"], dtype=float)
    if values.ndim != 2:
        raise RecordingError(f"{path}: 'action' has shape {values.shape}, expected (N, J)")
    if "timestamp" in data:
        times = np.asarray(data["timestamp"], dtype=float)
    elif input_rate:
        times = np.arange(len(values)) / input_rate
    else:
        raise RecordingError(f"{path} has no 'timestamp' array; pass --input-rate HZ to give the stamps")
    if times.shape != (len(values),):
        raise RecordingError(f"{path}: 'timestamp' has shape {times.shape}, expected ({len(values)},)")
    episode_ids = np.asarray(data["episode_index"]) if "episode_index" in data else np.zeros(len(values), int)
    episodes = []
    for ep in dict.fromkeys(episode_ids.tolist()):
        mask = episode_ids == ep
        t, q = times[mask], values[mask]
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise RecordingError(f"{path}: episode {ep} contains NaN or inf")
        if len(t) < 8 or np.any(np.diff(t) <= 0):
            raise RecordingError(f"{path}: episode {ep} needs >= 8 samples with increasing time stamps")
        episodes.append(Episode(index=int(ep), times=t - t[0], values=q))
    return episodes


def select_episodes[E](episodes: list[E], wanted: list[int] | None) -> list[E]:
    """Episodes whose position in the file (0-based) is in ``wanted`` (all when None)."""
    if wanted is None:
        return episodes
    bad = [i for i in wanted if not 0 <= i < len(episodes)]
    if bad:
        raise RecordingError(f"episodes {bad} do not exist; the file has episodes 0..{len(episodes) - 1}")
    return [episodes[i] for i in wanted]
