"""``EpisodeMeta``: the per-episode metadata file (``meta/uttg/episodes/episode_NNNNNN.json``), typed and versioned.

The keys are described in :mod:`uttg_collect.dataset.episode_store`. ``schema`` carries the version
(``"uttg_collect.episode/1"``); a file without it was written before the field existed and reads as version 1.
Keys this version does not know are kept in ``extra`` and written back, so an older reader never drops them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from uttg_collect.errors import UttgError

SCHEMA_NAME = "uttg_collect.episode"
VERSION = 1


class EpisodeMetaError(UttgError, ValueError):
    """A metadata file this version cannot read (a newer schema, or not an episode record)."""


@dataclass
class EpisodeMeta:
    task: str = ""
    robot: str | None = None
    env: str | None = None
    #: mode and predict as the user chose them (None when an explicit method overrode them)
    mode: str | None = None
    predict: bool | None = None
    #: the method spec the generator ran (``uttg_collect.methods``)
    method: str | None = None
    clock: str | None = None
    rates: dict[str, Any] = field(default_factory=dict)
    limits: dict[str, Any] = field(default_factory=dict)
    gripper_margin: float | None = None
    actuator_groups: list[list[int]] | None = None
    software: dict[str, Any] = field(default_factory=dict)
    cameras: list[str] = field(default_factory=list)
    image_size: list[int] | None = None
    scene: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)
    outcome: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    follower: dict[str, Any] = field(default_factory=dict)
    ik: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)
    servo: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, Any] = field(default_factory=dict)
    episode_index: int | None = None
    version: int = VERSION
    #: keys this version does not know, kept as they were
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object (``schema`` first; ``episode_index`` only when known)."""
        out: dict[str, Any] = {"schema": f"{SCHEMA_NAME}/{self.version}"}
        if self.episode_index is not None:
            out["episode_index"] = self.episode_index
        for f in fields(self):
            if f.name not in ("episode_index", "version", "extra"):
                out[f.name] = getattr(self, f.name)
        out.update(self.extra)
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> EpisodeMeta:
        """Read a file's object; without ``schema`` it is version 1 (written before the field existed)."""
        if not isinstance(data, dict):
            raise EpisodeMetaError(f"episode metadata must be a JSON object, got {type(data).__name__}")
        data = dict(data)
        schema = data.pop("schema", None)
        version = VERSION
        if schema is not None:
            name, _, number = str(schema).partition("/")
            if name != SCHEMA_NAME or not number.isdigit():
                raise EpisodeMetaError(f"schema {schema!r} is not an episode record ({SCHEMA_NAME}/N)")
            version = int(number)
            if version > VERSION:
                raise EpisodeMetaError(
                    f"episode record version {version} is newer than this uttg_collect "
                    f"reads ({VERSION}); update uttg_collect"
                )
        known = {f.name for f in fields(cls)} - {"version", "extra"}
        values = {k: data.pop(k) for k in list(data) if k in known}
        return cls(**values, version=version, extra=data)
