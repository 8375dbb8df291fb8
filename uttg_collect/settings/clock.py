"""Which clock runs an episode: the simulated one when there is a sim and no live input, else the wall clock.

Both entry points (``uttg-record --clock``, ``--teleop.clock``) call :func:`choose_clock`, so ``auto`` means
the same thing everywhere.
"""

from __future__ import annotations

from uttg_collect.errors import ConfigError

CLOCKS = ("auto", "sim", "wall")


class ClockChoiceError(ConfigError):
    """A clock that cannot run this input or robot; the message says which flag to change."""


def choose_clock(
    requested: str,
    live_source: bool,
    has_sim: bool,
    flag: str = "--clock",
    source_flag: str = "--source.type",
    source_name: str = "",
) -> str:
    """``"sim"`` or ``"wall"`` for ``requested`` (auto | sim | wall).

    ``live_source``: the input is a person or device in real time (it needs the wall clock); ``has_sim``: a
    simulation steps with the commands (the simulated clock needs one). ``flag``/``source_flag`` are the
    flags as the user spells them, for the message.
    """
    if requested not in CLOCKS:
        raise ClockChoiceError(f"{flag} must be one of {', '.join(CLOCKS)}, got {requested!r}")
    if requested == "wall" or (requested == "auto" and (live_source or not has_sim)):
        return "wall"
    if not has_sim:
        raise ClockChoiceError(
            f"{flag} sim needs a simulated robot (--robot.type=uttg_sim_aloha|uttg_sim_franka); "
            f"use {flag} wall with other robots"
        )
    if live_source:
        what = f"{source_flag} {source_name}".strip()
        raise ClockChoiceError(f"{what} is live input: it needs {flag} wall (or auto)")
    return "sim"
