"""An episode's UTTG record (``meta/uttg/episodes/episode_NNNNNN.json`` + ``.npz``), read tolerantly.

The JSON (scene, rates, limits, outcome) and the arrays (raw input, command stream) are loaded separately:
a missing or damaged ``.npz`` still leaves the scene and outcome usable, and each mode asks only for what it
needs (``require_*``), with a message naming the missing piece and the recorder that writes it.
"""

from __future__ import annotations

import logging
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.dataset.episode_meta import EpisodeMeta, EpisodeMetaError
from uttg_collect.dataset.episode_store import episode_paths, read_json
from uttg_collect.replay.errors import RECORD_WRITER, EpisodeReadError, MissingFieldError
from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)


def _relative(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


@dataclass
class EpisodeRecord:
    """Metadata and arrays of one episode; ``problems`` lists what could not be read."""

    index: int
    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]
    npz_path: str
    problems: list[str] = field(default_factory=list)

    # ---- scene and settings -------------------------------------------------------------------------------
    @property
    def env(self) -> str | None:
        return self.meta.get("env")

    @property
    def robot(self) -> str | None:
        return self.meta.get("robot")

    @property
    def method(self) -> str | None:
        return self.meta.get("method")

    def rate(self, key: str) -> float | None:
        value = (self.meta.get("rates") or {}).get(key)
        return float(value) if value else None

    def scene(self) -> tuple[int | None, dict[str, np.ndarray]]:
        """Seed and initial object poses (``env.reset`` keywords)."""
        scene = self.meta.get("scene")
        if not scene:
            raise MissingFieldError(
                f"episode {self.index}: its record has no initial scene ('scene'); it is written by {RECORD_WRITER}"
            )
        poses = {k: np.asarray(v, dtype=float) for k, v in scene.items() if k.endswith("_pose")}
        seed = scene.get("seed")
        return (int(seed) if seed is not None else None), poses

    def limits(self) -> JointLimits | None:
        lim = self.meta.get("limits")
        if not lim:
            return None
        return JointLimits(
            np.asarray(lim["lower"], float),
            np.asarray(lim["upper"], float),
            np.asarray(lim["velocity"], float),
            np.asarray(lim["acceleration"], float),
            np.asarray(lim["jerk"], float),
            tuple(lim.get("names", ())),
        )

    # ---- arrays -----------------------------------------------------------------------------------------
    @property
    def input_kind(self) -> str | None:
        kind = self.arrays.get("input_kind")
        return None if kind is None else str(kind)

    @property
    def has_input(self) -> bool:
        kind = self.input_kind
        return (
            "input_stamp" in self.arrays
            and "input_arrival" in self.arrays
            and ((kind == "joints" and "input_q" in self.arrays) or (kind == "poses" and "input_pose" in self.arrays))
        )

    @property
    def has_commands(self) -> bool:
        return "command_t" in self.arrays and "command_q" in self.arrays and len(self.arrays["command_t"]) > 0

    def _missing(self, what: str, keys: str) -> MissingFieldError:
        why = f" ({'; '.join(self.problems)})" if self.problems else ""
        return MissingFieldError(
            f"episode {self.index}: no {what} in {self.npz_path} (arrays {keys}){why}; it is written by {RECORD_WRITER}"
        )

    def require_input(self) -> None:
        if not self.has_input:
            raise self._missing("raw operator input", "input_kind, input_stamp, input_arrival, input_q|input_pose")

    def require_commands(self) -> None:
        if not self.has_commands:
            raise self._missing("output-rate command stream", "command_t, command_q")


def load_record(root: str | Path, index: int) -> EpisodeRecord:
    """Episode ``index``'s record; :class:`MissingFieldError` when it has none, :class:`EpisodeReadError`
    when its JSON is damaged (a damaged ``.npz`` only empties ``arrays`` and adds to ``problems``)."""
    root = Path(root)
    json_path, npz_path = episode_paths(root, index)
    rel_json, rel_npz = _relative(json_path, root), _relative(npz_path, root)
    if not json_path.is_file():
        raise MissingFieldError(
            f"episode {index} has no UTTG record ({rel_json}): its initial scene, rates, limits and raw operator "
            f"input are unknown. They are written by {RECORD_WRITER}; datasets from other recorders can only "
            "be evaluated from their LeRobot columns"
        )
    try:
        meta = read_json(json_path)
    except (OSError, ValueError) as err:
        raise EpisodeReadError(index, rel_json, f"unreadable JSON ({err})") from err
    try:
        meta = EpisodeMeta.from_json(meta).to_json()  # checks the version; a file without one is version 1
    except EpisodeMetaError as err:
        raise EpisodeReadError(index, rel_json, str(err)) from err
    record = EpisodeRecord(index, meta, {}, rel_npz)
    if not npz_path.is_file():
        record.problems.append(f"{rel_npz} is missing")
        return record
    try:
        with np.load(npz_path, allow_pickle=False) as npz:
            record.arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        record.problems.append(f"{rel_npz} is unreadable ({type(err).__name__}: {err})")
        logger.error("episode %d: %s is unreadable (%s)", index, rel_npz, err)
    return record
