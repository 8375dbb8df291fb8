"""The root of uttg_collect's own exceptions.

``UttgError`` is what a caller catches to tell "uttg_collect refused or failed, with a message for the user"
from a bug. ``ConfigError`` is a configuration (flag, YAML key, file, rate, parameter) that cannot work: the
CLIs print its message as one line and exit with code 2.
"""

from __future__ import annotations


class UttgError(Exception):
    """Base class of uttg_collect's exceptions."""


class ConfigError(UttgError, ValueError):
    """A configuration that cannot work; the message names the flag or YAML key and what is allowed."""
