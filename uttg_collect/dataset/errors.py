"""Exceptions of the dataset layer; each message names the path and what to do."""

from __future__ import annotations

from uttg_collect.errors import UttgError


class DatasetError(UttgError, RuntimeError):
    """Base class of dataset errors."""


class DatasetExistsError(DatasetError, FileExistsError):
    """The dataset root exists and ``--resume true`` was not given."""


class DatasetIncompatibleError(DatasetError, ValueError):
    """Resuming into a dataset recorded with another robot, fps, camera set or image size."""


class DatasetWriteError(DatasetError, OSError):
    """Writing an episode failed (disk full, permissions); episodes saved before it are intact."""


class DatasetRecoveryError(DatasetError):
    """A dataset root that cannot be repaired (no readable metadata at all)."""
