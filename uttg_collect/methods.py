"""Build any up-conversion method from its name: ``zoh``, ``linear``, ``ruckig``, ``uttg-precise``,
``uttg-rapid``, ``uttg-precise+kf``, ``uttg-rapid+kf``, the tuned presets ``uttg-smooth`` / ``uttg-fast``, and
the anchors ``oneeuro`` (One Euro filter, then ``linear``; ``min_cutoff``, ``beta``, ``d_cutoff``) and
``lerobot-linear`` (LeRobot's ``ActionInterpolator``, imported only when asked for).

Parameters ride on the name, colon-separated, e.g. ``uttg-rapid+kf:mu=0.3:horizon_ms=30``. A key is a field
name of ``GeneratorConfig`` / ``PredictorConfig`` / the One Euro filter, or one of these short names
(:data:`uttg_collect.method_spec.ALIASES`); two keys for one field in one spec are refused:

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

from uttg_collect.method_spec import (
    BASE_METHODS,
    MethodSpec,
    UnknownMethodError,
    parse_params,
    periods,
    resolved,
)
from uttg_collect.trajectory.baselines import LinearInterpolation, RuckigTracker, ZeroOrderHold
from uttg_collect.trajectory.follower import Follower
from uttg_collect.trajectory.generator import GeneratorConfig, Mode, OnlineGenerator
from uttg_collect.trajectory.grouped import GroupedFollower
from uttg_collect.trajectory.limits import JointLimits

__all__ = [
    "BASE_METHODS",
    "MODES",
    "PRESETS",
    "MethodSpec",
    "UnknownMethodError",
    "available_methods",
    "make_follower",
    "parse_method",
]

#: Tuned operating points (see docs/benchmarks.md), one typed spec each; retune by editing the values.
PRESETS: dict[str, MethodSpec] = {
    # Smoothness first: knots on a grid 1.5 input periods after each sample, one predicted point, strong
    # smoothing, the samples speed-adaptively smoothed first (min_cutoff 1 Hz, beta 256: encoder-tick flicker
    # at rest is filtered, motion hardly lagged). (``jump_periods`` stays at its default: with 8 or 25 the
    # scripted ALOHA operator's step-like gripper and arm targets went through the spline instead of a
    # quintic, and 2 of 8 grasps failed.)
    "uttg-smooth": MethodSpec(
        "uttg-rapid+kf",
        generator={
            "grid_latency": periods(1.5),
            "prediction_horizon": periods(0),
            "prediction_points": 1,
            "mu": 0.5,
            "replan_every_tick": False,
            "reach_fraction": 0.9,
            "adaptive_min_cutoff": 1.0,
            "adaptive_beta": 256.0,
        },
        predictor={"process_noise": 2.0},
    ),
    # Latency first: knots one input period after each sample, three predicted points leading by 1.25 input
    # periods with a light weight, light smoothing, the same speed-adaptive smoothing of the samples (it keeps
    # the predictor from extrapolating encoder ticks). (Knots half a period out reached 14 ms at 25 Hz, but at
    # 50 Hz their 10 ms horizon left no room to brake and the error grew to ~90 mrad.)
    "uttg-fast": MethodSpec(
        "uttg-rapid+kf",
        generator={
            "grid_latency": periods(1),
            "prediction_horizon": periods(1.25),
            "prediction_points": 3,
            "prediction_weight": 0.05,
            "mu": 0.8,
            "replan_every_tick": False,
            "reach_fraction": 0.9,
            "adaptive_min_cutoff": 1.0,
            "adaptive_beta": 256.0,
        },
        predictor={"process_noise": 5.0},
    ),
}

#: ``--generator.mode`` of ``uttg-record`` and the LeRobot teleoperator -> method (with the predictor)
MODES = {"smooth": "uttg-smooth", "fast": "uttg-fast", "precise": "uttg-precise+kf", "rapid": "uttg-rapid+kf"}


def available_methods() -> list[str]:
    return list(BASE_METHODS) + list(PRESETS)


def parse_method(spec: str) -> MethodSpec:
    """``"uttg-rapid+kf:mu=0.3"`` -> ``MethodSpec("uttg-rapid+kf", {"mu": 0.3})``, presets expanded."""
    name, *params = spec.strip().split(":")
    preset = PRESETS.get(name)
    base = preset.base if preset is not None else name
    if preset is None and name not in BASE_METHODS:
        raise UnknownMethodError(f"unknown method {name!r}; choose from {', '.join(available_methods())}")
    given = parse_params(base, params, spec)
    return preset.overridden(given) if preset is not None else given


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
    return build_follower(parse_method(spec), limits, rate_in, rate_out, spec)


def build_follower(
    method: MethodSpec, limits: JointLimits, rate_in: float, rate_out: float, spec: str | None = None
) -> Follower:
    """The follower of a parsed spec (one actuator group); ``spec`` names it in error messages."""
    spec = spec if spec is not None else method.canonical()
    name, input_period = method.base, 1.0 / rate_in
    if name == "zoh":
        return ZeroOrderHold(limits)
    if name == "linear":
        return LinearInterpolation(limits, input_period)
    if name == "ruckig":
        return RuckigTracker(limits)
    if name == "oneeuro":
        from uttg_collect.trajectory.one_euro import OneEuroInterpolation

        try:
            return OneEuroInterpolation(limits, input_period, **resolved(method, "one_euro", input_period))
        except ValueError as err:
            raise UnknownMethodError(f"bad parameters in {spec!r}: {err}") from err
    if name == "lerobot-linear":
        from uttg_collect.lerobot_baseline import LeRobotLinear  # imports LeRobot and torch: only when asked

        return LeRobotLinear(limits, rate_in, rate_out)

    mode = Mode.PRECISE if name.startswith("uttg-precise") else Mode.RAPID
    try:
        config = GeneratorConfig(
            mode=mode,
            input_period=input_period,
            output_period=1.0 / rate_out,
            **resolved(method, "generator", input_period),
        )
    except (ValueError, TypeError) as err:
        raise UnknownMethodError(f"bad parameters in {spec!r}: {err}") from err
    predictor = None
    if name.endswith("+kf"):
        from uttg_collect.predict.kalman_predictor import KalmanPredictor, PredictorConfig  # filterpy: ~1-4 s

        try:
            predictor_config = PredictorConfig(input_period=input_period, **resolved(method, "predictor", input_period))
        except (ValueError, TypeError) as err:
            raise UnknownMethodError(f"bad predictor parameters in {spec!r}: {err}") from err
        predictor = KalmanPredictor(limits.num_joints, predictor_config)
    return OnlineGenerator(limits, config, predictor)
