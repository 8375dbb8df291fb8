"""Build any up-conversion method from its name: ``zoh``, ``linear``, ``ruckig``, ``uttg-precise``,
``uttg-rapid``, ``uttg-precise+kf``, ``uttg-rapid+kf``, the tuned presets ``uttg-smooth`` / ``uttg-fast``, and
the anchors ``oneeuro`` (One Euro filter, then ``linear``; ``min_cutoff``, ``beta``, ``d_cutoff``) and
``lerobot-linear`` (LeRobot's ``ActionInterpolator``, imported only when asked for).

Parameters ride on the name, colon-separated, e.g. ``uttg-rapid+kf:mu=0.3:horizon_ms=30``:

=============== ============================================================================
``mu``          smoothing trade-off (0.999 precise, 0.5 rapid)
``t_ref_ms``    lambda normalisation period (default: the input period)
``lookahead``   precise mode: queue depth (latency ~ lookahead x input period)
``horizon_ms``  predictor lead: how far ahead of the newest sample the predicted points look
``points``      number of predicted points after the newest target
``grid_ms``     rapid mode: knots at (newest stamp + grid_ms + k x spacing) instead of a receding horizon
``grid_periods``, ``horizon_periods``: the same two in input periods (what the presets use)
``spacing_ms``  rapid mode: knot spacing (default: the input period); ``hold`` 1 = hold one prediction
``tick``        rapid mode: 1 = re-plan every output period (paper), 0 = only when an input arrives
``weight``      data weight of the predicted point
``q``           predictor process noise q_c; ``sigma_mrad`` its measurement noise; ``model`` cv|ca
``jerk``        1/0: include jerk in time scaling (default 1)
``reach``       rapid mode: pull knot targets back to this fraction of what the limits can reach in time
``jump``        a target farther than this many input periods at full speed gets a stop-and-go quintic
``min_cutoff``  speed-adaptive smoothing: One Euro on the samples, cutoff min_cutoff + beta x speed [Hz]
                (``beta``, ``d_cutoff`` as in ``oneeuro``); ``lead_speed`` [rad/s]: predicted knots lead by
                speed / (speed + lead_speed) of the prediction (see docs/generator.md)
=============== ============================================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.baselines import LinearInterpolation, RuckigTracker, ZeroOrderHold
from uttg_collect.trajectory.follower import Follower
from uttg_collect.trajectory.generator import GeneratorConfig, Mode, OnlineGenerator
from uttg_collect.trajectory.grouped import GroupedFollower
from uttg_collect.trajectory.limits import JointLimits


class UnknownMethodError(UttgError, ValueError):
    """A method name or parameter that does not exist."""


#: Tuned operating points (see docs/benchmarks.md): name -> (base method, parameters).
PRESETS: dict[str, tuple[str, dict[str, str]]] = {
    # Smoothness first: knots on a grid 1.5 input periods after each sample, one predicted point, strong
    # smoothing. (``jump`` stays at its default: with jump=8 or 25 the scripted ALOHA operator's step-like
    # gripper and arm targets went through the spline instead of a quintic, and 2 of 8 grasps failed.) A causal linear method cannot reach MAV 0.6x linear at <= linear's latency on human
    # recordings (scripts/study_causal_bound.py), so this point trades latency for smoothness.
    "uttg-smooth": (
        "uttg-rapid+kf",
        {"grid_periods": "1.5", "horizon_periods": "0", "points": "1", "mu": "0.5", "q": "2", "tick": "0",
         "reach": "0.9", "min_cutoff": "1", "beta": "256"},
    ),
    # Both: One Euro (min_cutoff 1 Hz, beta 256 Hz per rad/s) on the samples kills resting encoder-tick
    # flicker (docs/generator.md, "Speed-adaptive smoothing"); fast also gets 3 loosely weighted predicted
    # knots, so its plans continue the motion instead of braking to rest 2 periods ahead.
    # Latency first: knots one input period after each sample, led by the predictor by the same amount,
    # light smoothing. (Knots half a period out with two predicted points reached 14 ms at 25 Hz, but at
    # 50 Hz their 10 ms horizon left no room to brake and the error grew to ~90 mrad: this one holds from
    # 10 to 50 Hz.)
    "uttg-fast": (
        "uttg-rapid+kf",
        {"grid_periods": "1", "horizon_periods": "1.25", "points": "3", "weight": "0.05", "mu": "0.8", "q": "5",
         "tick": "0", "reach": "0.9", "min_cutoff": "1", "beta": "256"},
    ),
}

BASE_METHODS = ("zoh", "linear", "ruckig", "uttg-precise", "uttg-rapid", "uttg-precise+kf", "uttg-rapid+kf",
                "oneeuro", "lerobot-linear")
_GENERATOR_KEYS = {"mu", "t_ref_ms", "lookahead", "horizon_ms", "weight", "jerk", "inserted_weight", "points", "spacing_ms", "hold", "grid_ms", "tick", "grid_periods", "horizon_periods", "jump", "reach", "min_cutoff", "beta", "d_cutoff", "lead_speed"}
_PREDICTOR_KEYS = {"q", "sigma_mrad", "model", "blend"}
_ONE_EURO_KEYS = {"min_cutoff", "beta", "d_cutoff"}  # Hz, s/rad, Hz (One Euro filter, Casiez et al. 2012)


#: ``--mode`` of ``uttg-record`` and the LeRobot teleoperator -> method spec (with the predictor)
MODES = {"smooth": "uttg-smooth", "fast": "uttg-fast", "precise": "uttg-precise+kf", "rapid": "uttg-rapid+kf"}


def method_for_mode(mode: str, predict: bool = True) -> str:
    """The method spec of a mode, with or without its Kalman predictor (``--predict false``)."""
    if mode not in MODES:
        raise UnknownMethodError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    spec = MODES[mode]
    if predict:
        return spec
    base, params = parse_method(spec)
    kept = [f"{k}={v}" for k, v in params.items() if k not in _PREDICTOR_KEYS]
    return ":".join([base.removesuffix("+kf"), *kept])


def available_methods() -> list[str]:
    return list(BASE_METHODS) + list(PRESETS)


def parse_method(spec: str) -> tuple[str, dict[str, str]]:
    """``"uttg-rapid+kf:mu=0.3"`` -> ``("uttg-rapid+kf", {"mu": "0.3"})``, presets expanded."""
    name, *params = spec.strip().split(":")
    overrides: dict[str, str] = {}
    for item in params:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise UnknownMethodError(f"method parameter {item!r} in {spec!r} must look like key=value")
        overrides[key] = value
    if name in PRESETS:
        base, preset = PRESETS[name]
        return base, {**preset, **overrides}
    if name not in BASE_METHODS:
        raise UnknownMethodError(f"unknown method {name!r}; choose from {', '.join(available_methods())}")
    return name, overrides


def _number(params: dict[str, str], key: str, spec: str) -> float:
    try:
        return float(params[key])
    except ValueError as err:
        raise UnknownMethodError(f"parameter {key}={params[key]!r} of {spec!r} is not a number") from err


def make_follower(
    spec: str,
    limits: JointLimits,
    rate_in: float,
    rate_out: float,
    groups: Sequence[Sequence[int]] | None = None,
) -> Follower:
    """A fresh follower for method ``spec`` with nominal input rate ``rate_in`` and output rate ``rate_out`` [Hz].

    ``groups`` (e.g. ``RobotConfig.actuator_groups``) splits the joints into independent actuators, each
    with its own generator; None plans all joints together.
    """
    if groups is not None and len(groups) > 1:
        return GroupedFollower(limits, groups, lambda sub: make_follower(spec, sub, rate_in, rate_out))
    name, params = parse_method(spec)
    input_period = 1.0 / rate_in
    allowed = (_GENERATOR_KEYS | _PREDICTOR_KEYS) if name.endswith("+kf") else _GENERATOR_KEYS
    if not name.startswith("uttg-"):
        allowed = _ONE_EURO_KEYS if name == "oneeuro" else set()
    unknown = set(params) - allowed
    if unknown:
        raise UnknownMethodError(
            f"method {name!r} takes no parameter(s) {sorted(unknown)}; it accepts {sorted(allowed) or 'none'}"
        )
    if name == "zoh":
        return ZeroOrderHold(limits)
    if name == "linear":
        return LinearInterpolation(limits, input_period)
    if name == "ruckig":
        return RuckigTracker(limits)
    if name == "oneeuro":
        from uttg_collect.trajectory.one_euro import OneEuroInterpolation

        values = {k: _number(params, k, spec) for k in params}
        try:
            return OneEuroInterpolation(limits, input_period, **values)
        except ValueError as err:
            raise UnknownMethodError(f"bad parameters in {spec!r}: {err}") from err
    if name == "lerobot-linear":
        from uttg_collect.lerobot_baseline import LeRobotLinear  # imports LeRobot and torch: only when asked

        return LeRobotLinear(limits, rate_in, rate_out)

    mode = Mode.PRECISE if name.startswith("uttg-precise") else Mode.RAPID
    config = GeneratorConfig(mode=mode, input_period=input_period, output_period=1.0 / rate_out)
    numeric = {k: _number(params, k, spec) for k in params if k != "model"}
    updates = {}
    if "mu" in numeric:
        updates["mu"] = numeric["mu"]
    if "t_ref_ms" in numeric:
        updates["t_ref"] = numeric["t_ref_ms"] / 1000.0
    if "lookahead" in numeric:
        updates["lookahead"] = int(numeric["lookahead"])
    if "horizon_ms" in numeric:
        updates["prediction_horizon"] = numeric["horizon_ms"] / 1000.0
    if "weight" in numeric:
        updates["prediction_weight"] = numeric["weight"]
    if "inserted_weight" in numeric:
        updates["inserted_weight"] = numeric["inserted_weight"]
    if "spacing_ms" in numeric:
        updates["knot_spacing"] = numeric["spacing_ms"] / 1000.0
    if "grid_periods" in numeric:
        updates["grid_latency"] = numeric["grid_periods"] * input_period
    if "horizon_periods" in numeric:
        updates["prediction_horizon"] = numeric["horizon_periods"] * input_period
    if "tick" in numeric:
        updates["replan_every_tick"] = bool(numeric["tick"])
    if "grid_ms" in numeric:
        updates["grid_latency"] = numeric["grid_ms"] / 1000.0
    if "hold" in numeric:
        updates["hold_prediction"] = bool(numeric["hold"])
    if "points" in numeric:
        updates["prediction_points"] = int(numeric["points"])
    if "jerk" in numeric:
        updates["use_jerk"] = bool(numeric["jerk"])
    if "reach" in numeric:
        updates["reach_fraction"] = numeric["reach"]
    if "jump" in numeric:
        updates["jump_periods"] = numeric["jump"]
    if "min_cutoff" in numeric:
        updates["adaptive_min_cutoff"] = numeric["min_cutoff"]
    if "beta" in numeric:
        updates["adaptive_beta"] = numeric["beta"]
    if "lead_speed" in numeric:
        updates["lead_speed"] = numeric["lead_speed"]
    if "d_cutoff" in numeric:
        updates["adaptive_d_cutoff"] = numeric["d_cutoff"]
    try:
        config = replace(config, **updates)
    except ValueError as err:
        raise UnknownMethodError(f"bad parameters in {spec!r}: {err}") from err

    predictor = None
    if name.endswith("+kf"):
        from uttg_collect.predict.kalman_predictor import KalmanPredictor, PredictorConfig  # filterpy: ~1-4 s

        predictor_config = PredictorConfig(input_period=input_period)
        p_updates = {}
        if "q" in numeric:
            p_updates["process_noise"] = numeric["q"]
        if "sigma_mrad" in numeric:
            p_updates["measurement_std"] = numeric["sigma_mrad"] / 1000.0
        if "blend" in numeric:
            p_updates["blend_periods"] = numeric["blend"]
        if "model" in params:
            p_updates["model"] = params["model"]
        try:
            predictor_config = replace(predictor_config, **p_updates)
        except ValueError as err:
            raise UnknownMethodError(f"bad predictor parameters in {spec!r}: {err}") from err
        predictor = KalmanPredictor(limits.num_joints, predictor_config)
    return OnlineGenerator(limits, config, predictor)
