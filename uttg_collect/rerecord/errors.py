"""Exceptions of the re-record: bad input (the whole run) and one source episode that cannot be used."""

from __future__ import annotations

from uttg_collect.errors import UttgError


class RerecordError(UttgError, RuntimeError):
    """Base class of re-record errors."""


class RerecordInputError(RerecordError, ValueError):
    """The input cannot be re-recorded at all (no such file or dataset, no episodes, wrong action width)."""


class SourceEpisodeError(RerecordError):
    """One source episode cannot be read or re-recorded; the others go on."""

    def __init__(self, episode: int, detail: str) -> None:
        super().__init__(f"source episode {episode}: {detail}")
        self.episode = episode
        self.detail = detail


class MergeError(RerecordError):
    """The shards could not be merged, or the merged dataset does not load."""
