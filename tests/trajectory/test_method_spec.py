"""Method spec strings: typed presets, generic parsing by field name, one alias table, exact round trip."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uttg_collect.method_spec import ALIASES, UTTG_METHODS, MethodSpec, Quantity, accepted_keys, field_types
from uttg_collect.methods import PRESETS, UnknownMethodError, make_follower, parse_method
from uttg_collect.trajectory.generator import GeneratorConfig
from uttg_collect.trajectory.limits import JointLimits


def test_presets_are_typed_specs_of_generator_and_predictor_fields():
    generator_fields = {f.name for f in dataclasses.fields(GeneratorConfig)}
    for name, preset in PRESETS.items():
        assert isinstance(preset, MethodSpec), name
        assert set(preset.generator) <= generator_fields
        assert set(preset.predictor) <= set(field_types("predictor"))
        assert parse_method(name) == preset


def test_a_preset_means_what_its_spec_string_says():
    written = (
        "uttg-rapid+kf:grid_periods=1.5:horizon_periods=0:points=1:mu=0.5:q=2:tick=0:reach=0.9:min_cutoff=1:beta=256"
    )
    assert parse_method(written) == PRESETS["uttg-smooth"]
    follower = make_follower("uttg-smooth", JointLimits.unlimited(2), 25.0, 200.0)
    assert follower.config.grid_latency == pytest.approx(1.5 / 25.0)
    assert follower.config.prediction_horizon == 0.0 and follower.config.replan_every_tick is False
    assert follower.predictor.config.process_noise == 2.0


def test_user_parameters_override_a_preset():
    follower = make_follower("uttg-smooth:horizon_ms=30", JointLimits.unlimited(1), 25.0, 200.0)
    assert follower.config.prediction_horizon == pytest.approx(0.03)


@pytest.mark.parametrize(
    ("spec", "names"),
    [
        ("uttg-rapid:horizon_ms=30:horizon_periods=1", ("horizon_ms", "horizon_periods")),
        ("uttg-rapid:grid_ms=30:grid_periods=1", ("grid_ms", "grid_periods")),
        ("uttg-rapid:prediction_points=2:points=1", ("prediction_points", "points")),
        ("uttg-rapid+kf:q=1:process_noise=2", ("q", "process_noise")),
    ],
)
def test_two_keys_for_one_field_are_an_error_naming_both(spec, names):
    with pytest.raises(UnknownMethodError) as err:
        parse_method(spec)
    assert all(name in str(err.value) for name in names)


def test_unknown_keys_list_the_accepted_ones():
    with pytest.raises(UnknownMethodError, match="horizon_ms") as err:
        parse_method("uttg-rapid:horizon=30")
    assert "horizon" in str(err.value)
    with pytest.raises(UnknownMethodError, match="accepts none"):
        parse_method("zoh:mu=0.5")
    with pytest.raises(UnknownMethodError, match="takes no parameter"):
        parse_method("uttg-rapid:q=2")  # a predictor key without the predictor


def test_every_generator_field_is_a_key_without_a_table_entry():
    keys = set(accepted_keys("uttg-rapid+kf"))
    settable = {f.name for f in dataclasses.fields(GeneratorConfig)} - {"mode", "input_period", "output_period"}
    assert settable <= keys
    assert {a.key for a in ALIASES} <= keys
    follower = make_follower("uttg-rapid:stale_periods=3:max_queue=7", JointLimits.unlimited(1), 30.0, 200.0)
    assert (follower.config.stale_periods, follower.config.max_queue) == (3.0, 7)


def _value(kind, unit):
    """Values a field of ``kind`` can take in a spec (finite, so that equality is exact)."""
    number = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
    base = typing_base(kind)
    if base is bool:
        strategy = st.booleans()
    elif base is int:
        strategy = st.integers(min_value=-1000, max_value=1000)
    elif base is str:
        strategy = st.sampled_from(["cv", "ca"])
    else:
        strategy = number.map(lambda v, u=unit: Quantity(v, u)) if unit else number
    return strategy | st.none() if type(None) in getattr(kind, "__args__", ()) else strategy


def typing_base(kind):
    args = [a for a in getattr(kind, "__args__", ()) if a is not type(None)]
    return args[0] if args else kind


@st.composite
def specs(draw) -> str:
    base = draw(st.sampled_from(UTTG_METHODS + ("oneeuro",)))
    groups = ("one_euro",) if base == "oneeuro" else (("generator", "predictor") if "+kf" in base else ("generator",))
    keys = []
    for group in groups:
        for name, kind in field_types(group).items():
            units = [a for a in ALIASES if a.group == group and a.field == name]
            choice = draw(st.sampled_from([None, *units]))
            if not draw(st.booleans()):
                continue
            value = draw(_value(kind, choice.unit if choice else None))
            spec = MethodSpec(base, **{group: {name: value}})
            keys.append(spec.canonical().split(":", 1)[1])
    return ":".join([base, *keys])


@settings(max_examples=200, deadline=None)
@given(specs())
def test_any_valid_spec_round_trips_through_its_canonical_string(spec):
    parsed = parse_method(spec)
    assert parse_method(parsed.canonical()) == parsed
