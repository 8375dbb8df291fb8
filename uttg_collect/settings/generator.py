"""``--generator.*`` (``uttg-record``) and ``--teleop.generator.*`` (LeRobot): the trajectory generator's settings.

One dataclass for both entry points, so a mode means the same method everywhere and the output rate has one
name (``rate_out``). The watchdog lives here too: it is part of what the generator does when input stops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uttg_collect.errors import ConfigError


class GeneratorSettingsError(ConfigError):
    """A ``generator.*`` setting that cannot work; the message names it and what is allowed."""


@dataclass
class GeneratorSettings:
    #: smooth | fast | precise | rapid (uttg-smooth, uttg-fast, uttg-precise+kf, uttg-rapid+kf)
    mode: str = "smooth"
    #: Kalman predictor on (the +kf variants) or off
    predict: bool = True
    #: any method spec (zoh, linear, ruckig, uttg-rapid+kf:mu=0.3, ...); overrides mode and predict
    method: str | None = None
    #: output (servo) rate: joint commands per second [Hz]
    rate_out: float = 200.0
    #: no input for this long: the command comes to rest until input resumes [s]
    watchdog_s: float = 0.5
    #: wall clock: how far ahead of the servo the planner computes each command; latency every input pays,
    #: slack for slow re-plans and a busy machine [ms]
    lookahead_ms: float = 20.0
    #: wall clock: run the servo thread at real-time priority (SCHED_FIFO) where the OS allows it (root,
    #: CAP_SYS_NICE or an rtprio limit); otherwise it runs at normal priority and the log says why
    realtime: bool = True

    def __post_init__(self) -> None:
        from uttg_collect.methods import MODES, UnknownMethodError, parse_method

        if self.mode not in MODES:
            raise GeneratorSettingsError(
                f"generator.mode {self.mode!r} is not one of {', '.join(MODES)}; or give a spec as generator.method"
            )
        for flag in ("predict", "realtime"):
            if not isinstance(getattr(self, flag), bool):
                raise GeneratorSettingsError(f"generator.{flag} must be true or false, got {getattr(self, flag)!r}")
        for name, unit in (("rate_out", "Hz"), ("watchdog_s", "s"), ("lookahead_ms", "ms")):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (math.isfinite(value) and value > 0)
            ):
                raise GeneratorSettingsError(f"generator.{name} must be a number > 0 [{unit}], got {value!r}")
        if self.method is not None:
            try:
                parse_method(self.method)
            except UnknownMethodError as err:
                raise GeneratorSettingsError(f"generator.method: {err}") from None

    @property
    def explicit(self) -> bool:
        """True when ``method`` was given (mode and predict then do not apply)."""
        return self.method is not None

    @property
    def lookahead_s(self) -> float:
        return self.lookahead_ms * 1e-3

    def method_spec(self) -> str:
        """The method spec these settings select (what ``make_follower`` and the planner process take)."""
        from uttg_collect.methods import MODES, parse_method

        if self.method is not None:
            return self.method
        spec = MODES[self.mode]
        return spec if self.predict else parse_method(spec).without_predictor().canonical()

    def labels(self) -> dict[str, object]:
        """Mode and predict as the user chose them (None when an explicit method overrides them)."""
        return {"mode": None if self.explicit else self.mode, "predict": None if self.explicit else self.predict}
