"""Typed method specs: ``"uttg-rapid+kf:mu=0.3:horizon_ms=30"`` <-> :class:`MethodSpec`.

A spec is a base method plus parameter values keyed by the field names of the config they set
(:class:`~uttg_collect.trajectory.generator.GeneratorConfig`, the Kalman predictor's ``PredictorConfig``, the
One Euro filter's arguments). Parsing goes by those field names, so a field added to a config is a valid key
at once; the only hand-written table is :data:`ALIASES`, the short and unit-bearing names (``horizon_ms``,
``grid_periods``, ``sigma_mrad``, ``tick``, ...). Two keys that set one field in the same spec are an error
naming both, never "the later one wins".

Values written in milliseconds, input periods or milliradians stay in those units (:class:`Quantity`) until
the follower is built, because "one input period" is only known then; this also makes
``parse -> canonical -> parse`` exact.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cache
from typing import Any, Union

from uttg_collect.errors import ConfigError

#: a parameter value: a number, a flag, a name, None (the config's own default rule), or a :class:`Quantity`
Value = Union[float, int, bool, str, None, "Quantity"]

#: methods without the generator; ``oneeuro`` takes the One Euro filter's arguments, the others nothing
PLAIN_METHODS = ("zoh", "linear", "ruckig", "oneeuro", "lerobot-linear")
UTTG_METHODS = ("uttg-precise", "uttg-rapid", "uttg-precise+kf", "uttg-rapid+kf")
BASE_METHODS = PLAIN_METHODS[:3] + UTTG_METHODS + PLAIN_METHODS[3:]
#: fields a spec does not set: the base picks the mode, the rates come from the caller
NOT_SPEC_FIELDS = frozenset({"mode", "input_period", "output_period"})


class UnknownMethodError(ConfigError):
    """A method name or parameter that does not exist, or a value it cannot take."""


@dataclass(frozen=True)
class Quantity:
    """A value in a spec unit: ``ms`` and ``mrad`` (thousandths of the SI unit) or ``periods`` (input periods)."""

    value: float
    unit: str

    def __post_init__(self) -> None:
        if self.unit not in ("ms", "mrad", "periods"):
            raise ValueError(f"unknown spec unit {self.unit!r}")

    def si(self, input_period: float) -> float:
        return self.value * input_period if self.unit == "periods" else self.value / 1000.0


def ms(value: float) -> Quantity:
    return Quantity(float(value), "ms")


def periods(value: float) -> Quantity:
    return Quantity(float(value), "periods")


def mrad(value: float) -> Quantity:
    return Quantity(float(value), "mrad")


@dataclass(frozen=True)
class Alias:
    """A short spec key for one config field; ``unit`` None: the field's own unit."""

    key: str
    group: str  # "generator" | "predictor"
    field: str
    unit: str | None = None


#: every short or unit-bearing key; any other key is a field name of the group's config
ALIASES: tuple[Alias, ...] = (
    Alias("t_ref_ms", "generator", "t_ref", "ms"),
    Alias("horizon_ms", "generator", "prediction_horizon", "ms"),
    Alias("horizon_periods", "generator", "prediction_horizon", "periods"),
    Alias("grid_ms", "generator", "grid_latency", "ms"),
    Alias("grid_periods", "generator", "grid_latency", "periods"),
    Alias("spacing_ms", "generator", "knot_spacing", "ms"),
    Alias("points", "generator", "prediction_points"),
    Alias("weight", "generator", "prediction_weight"),
    Alias("hold", "generator", "hold_prediction"),
    Alias("tick", "generator", "replan_every_tick"),
    Alias("jerk", "generator", "use_jerk"),
    Alias("reach", "generator", "reach_fraction"),
    Alias("jump", "generator", "jump_periods"),
    # speed-adaptive smoothing of the samples (docs/generator.md); for ``oneeuro`` the same keys are the
    # filter's own arguments
    Alias("min_cutoff", "generator", "adaptive_min_cutoff"),
    Alias("beta", "generator", "adaptive_beta"),
    Alias("d_cutoff", "generator", "adaptive_d_cutoff"),
    Alias("q", "predictor", "process_noise"),
    Alias("sigma_mrad", "predictor", "measurement_std", "mrad"),
    Alias("blend", "predictor", "blend_periods"),
)
_BY_KEY = {a.key: a for a in ALIASES}


@cache
def field_types(group: str) -> dict[str, Any]:
    """Settable fields of a group's config -> their type (imports the predictor, i.e. filterpy, on demand)."""
    if group == "generator":
        from uttg_collect.trajectory.generator import GeneratorConfig

        hints = typing.get_type_hints(GeneratorConfig)
        return {f.name: hints[f.name] for f in fields(GeneratorConfig) if f.name not in NOT_SPEC_FIELDS}
    if group == "predictor":
        from uttg_collect.predict.kalman_predictor import PredictorConfig

        hints = typing.get_type_hints(PredictorConfig)
        return {f.name: hints[f.name] for f in fields(PredictorConfig) if f.name not in NOT_SPEC_FIELDS}
    if group == "one_euro":
        from uttg_collect.trajectory.one_euro import OneEuroInterpolation

        hints = typing.get_type_hints(OneEuroInterpolation.__init__)
        return {k: v for k, v in hints.items() if k not in ("limits", "input_period", "return")}
    raise ValueError(f"unknown parameter group {group!r}")


def groups_of(base: str) -> tuple[str, ...]:
    """The parameter groups a base method takes."""
    if base == "oneeuro":
        return ("one_euro",)
    if base in UTTG_METHODS:
        return ("generator", "predictor") if base.endswith("+kf") else ("generator",)
    return ()


@dataclass(frozen=True)
class MethodSpec:
    """A base method and the config fields it overrides (``{field name: value}`` per group)."""

    base: str
    generator: Mapping[str, Value] = field(default_factory=dict)
    predictor: Mapping[str, Value] = field(default_factory=dict)
    one_euro: Mapping[str, Value] = field(default_factory=dict)

    def group(self, name: str) -> Mapping[str, Value]:
        return {"generator": self.generator, "predictor": self.predictor, "one_euro": self.one_euro}[name]

    def overridden(self, other: MethodSpec) -> MethodSpec:
        """This spec with ``other``'s values on top (a preset plus the user's parameters)."""
        return MethodSpec(
            self.base,
            {**self.generator, **other.generator},
            {**self.predictor, **other.predictor},
            {**self.one_euro, **other.one_euro},
        )

    def without_predictor(self) -> MethodSpec:
        """The same method without its Kalman predictor (``--generator.predict false``)."""
        return MethodSpec(self.base.removesuffix("+kf"), dict(self.generator), {}, dict(self.one_euro))

    def canonical(self) -> str:
        """The spec string that parses back to this spec: sorted keys, aliases where a unit needs one."""
        items = []
        for group in ("generator", "predictor", "one_euro"):
            for name, value in self.group(group).items():
                items.append(f"{_key_for(group, name, value)}={_format(value)}")
        return ":".join([self.base, *sorted(items)])

    def __str__(self) -> str:
        return self.canonical()


def accepted_keys(base: str) -> list[str]:
    """Every key ``base`` takes: field names and aliases."""
    keys: set[str] = set()
    for group in groups_of(base):
        keys |= set(field_types(group))
        keys |= {a.key for a in ALIASES if a.group == group}
    return sorted(keys)


def parse_params(base: str, params: list[str], spec: str) -> MethodSpec:
    """The typed values of ``key=value`` items for ``base`` (see module docstring)."""
    groups = groups_of(base)
    values: dict[str, dict[str, Value]] = {"generator": {}, "predictor": {}, "one_euro": {}}
    given_as: dict[tuple[str, str], str] = {}
    unknown = []
    for item in params:
        key, sep, text = item.partition("=")
        if not sep or not key or not text:
            raise UnknownMethodError(f"method parameter {item!r} in {spec!r} must look like key=value")
        target = _resolve_key(key, groups)
        if target is None:
            unknown.append(key)
            continue
        group, name, unit = target
        if (group, name) in given_as:
            first = given_as[(group, name)]
            what = f"{first} is given twice" if first == key else f"{first} and {key} both set {name}"
            raise UnknownMethodError(f"{what} in {spec!r}; give one of them")
        given_as[(group, name)] = key
        values[group][name] = _convert(text, field_types(group)[name], unit, key, spec)
    if unknown:
        accepted = accepted_keys(base)
        raise UnknownMethodError(
            f"method {base!r} takes no parameter(s) {sorted(unknown)}; it accepts {', '.join(accepted) or 'none'}"
        )
    return MethodSpec(base, values["generator"], values["predictor"], values["one_euro"])


def _resolve_key(key: str, groups: tuple[str, ...]) -> tuple[str, str, str | None] | None:
    alias = _BY_KEY.get(key)
    if alias is not None and alias.group in groups:
        return alias.group, alias.field, alias.unit
    for group in groups:
        if key in field_types(group):
            return group, key, None
    return None


def _convert(text: str, kind: Any, unit: str | None, key: str, spec: str) -> Value:
    """``text`` as the field's type; ``none`` for fields that may be None."""
    args = typing.get_args(kind)
    if type(None) in args:
        if text.lower() == "none":
            return None
        kind = next(a for a in args if a is not type(None))
    if kind is bool:
        lowered = text.lower()
        if lowered in ("1", "true", "yes", "on"):
            return True
        if lowered in ("0", "false", "no", "off"):
            return False
        try:
            return float(text) != 0.0  # as the spec strings always read: any other number is on
        except ValueError:
            pass
        raise UnknownMethodError(f"parameter {key}={text!r} of {spec!r} must be 1 or 0 (true or false)")
    if kind is str:
        return text
    try:
        number = float(text)
    except ValueError:
        raise UnknownMethodError(f"parameter {key}={text!r} of {spec!r} is not a number") from None
    if kind is int:
        if not (math.isfinite(number) and number == int(number)):
            raise UnknownMethodError(f"parameter {key}={text!r} of {spec!r} must be an integer")
        return int(number)
    return Quantity(number, unit) if unit else number


def _key_for(group: str, name: str, value: Value) -> str:
    unit = value.unit if isinstance(value, Quantity) else None
    for alias in ALIASES:
        if alias.group == group and alias.field == name and alias.unit == unit:
            return alias.key
    return name


def _format(value: Value) -> str:
    if isinstance(value, Quantity):
        return _format(value.value)
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def resolved(spec: MethodSpec, group: str, input_period: float) -> dict[str, Any]:
    """A group's values in SI units, ready for its config's constructor."""
    return {k: (v.si(input_period) if isinstance(v, Quantity) else v) for k, v in spec.group(group).items()}
