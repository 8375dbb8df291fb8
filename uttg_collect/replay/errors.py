"""Exceptions of replay and dataset evaluation; each message says what is missing and how to get it."""

from __future__ import annotations

from uttg_collect.errors import UttgError

#: the first uttg-record release writing ``meta/uttg/`` episode records (schema ``uttg_collect.episode/1``)
RECORD_WRITER = "uttg-record (uttg-collect >= 0.1.0, episode schema uttg_collect.episode/1)"


class ReplayError(UttgError, RuntimeError):
    """Base class of replay/evaluation errors."""


class NotADatasetError(ReplayError, FileNotFoundError):
    """The root is not a LeRobot v3 dataset (no ``meta/info.json``, wrong version, unreadable metadata)."""


class UnknownEpisodeError(ReplayError, IndexError):
    """An episode index the dataset does not have."""


class MissingFieldError(ReplayError, KeyError):
    """The dataset lacks what a mode needs (initial scene, raw input, command stream).

    ``str()`` is the message itself (``KeyError`` would quote it).
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class EpisodeReadError(ReplayError, OSError):
    """One episode's data, video or record file cannot be read; other episodes may be fine."""

    def __init__(self, episode: int, path: str, detail: str) -> None:
        super().__init__(f"episode {episode}: {path}: {detail}")
        self.episode = episode
        self.path = path
        self.detail = detail
