"""A draccus choice type over one of LeRobot's registries, minus the project's own wrapper in it.

Why: draccus builds the argument parser for every choice of every nested choice field up front. ``uttg`` is a
teleoperator whose leader source holds a teleoperator, and ``uttg_servo`` a robot that holds a robot; with
LeRobot's plain config types the parser would nest each inside itself without end (RecursionError in every
LeRobot CLI). A subclass names the registry and the wrapper to cut; choices are looked up when the parser is
built, so devices registered by other plugins are included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar


@dataclass
class RegistryChoice:
    """Structural ``ChoiceType`` for draccus; a field-less dataclass because draccus only expands ``X | None``
    fields whose ``X`` is one. Subclasses implement ``_registry`` and ``_excluded`` and set ``_what``."""

    _what: ClassVar[str] = "device"

    @classmethod
    def _registry(cls) -> dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def _excluded(cls, config_class: Any) -> bool:
        raise NotImplementedError

    @classmethod
    def get_known_choices(cls) -> dict[str, Any]:
        return {name: c for name, c in cls._registry().items() if not cls._excluded(c)}

    @classmethod
    def get_choice_class(cls, name: str) -> Any:
        return cls.get_known_choices()[name]  # KeyError: draccus reports the unknown choice

    @classmethod
    def get_choice_name(cls, subcls: type) -> str:
        for name, choice in cls.get_known_choices().items():
            if choice is subcls:
                return name
        raise ValueError(f"{subcls} is not a {cls._what}")

    @classmethod
    def default_choice_name(cls) -> str | None:
        return None
