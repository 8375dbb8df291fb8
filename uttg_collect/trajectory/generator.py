"""UTTG's online trajectory generator: a smoothing spline re-planned on every input (spec §5).

Two modes (the paper's):

- **precise** (mu ~ 0.999): targets queue up (at most 50); each plan runs through the queue at the nominal
  input period and only its first segment is executed; at that knot the next plan starts from the exact
  state. Every waypoint is passed; latency ~ queue depth x input period (``lookahead``).
- **rapid** (mu = 0.5): the newest target wins; the plan is re-solved from the current state every output
  period (or on each input) through a few knots ahead: by default a receding horizon (now + k x spacing),
  or a grid anchored at the newest sample's stamp (``grid_latency``). Lower latency, more smoothing.

Both start with a synchronized quintic from the robot's state to the first target, impose the exact
(q, qd, qdd) of the running plan at every switch (C2 across re-plans), end every plan at rest (an input stall
comes to rest by itself) and are time-scaled into the limits; a plan that cannot meet them is not used.
A target too far for a spline (a jump) gets a quintic move like the start. An optional predictor
(``MotionPredictor``) supplies predicted knots after the newest target (and in rapid mode leads it).
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass
from typing import cast

import numpy as np

from uttg_collect.trajectory.adaptive import lead_factor
from uttg_collect.trajectory.chained import ChainedTrajectory
from uttg_collect.trajectory.compiled.arrays import c_floats
from uttg_collect.trajectory.compiled.reach import within_reach
from uttg_collect.trajectory.follower import Follower, State
from uttg_collect.trajectory.input_stage import InputStage, MotionPredictor, SampleInput
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.one_euro import OneEuroFilter
from uttg_collect.trajectory.piecewise import GroupedPlan, PiecewisePolynomial, Trajectory
from uttg_collect.trajectory.plan_builder import PlanRequest, build_plan
from uttg_collect.trajectory.ptp import plan_ptp
from uttg_collect.trajectory.types import FloatArray


class Mode(enum.Enum):
    PRECISE = "precise"
    RAPID = "rapid"


class PlanOutcome(enum.Enum):
    SWITCHED = "switched"  # a new spline plan runs from the switch instant
    MOVED = "moved"  # a quintic to the first target runs (the spline would have left the position limits)
    KEPT = "kept"  # no feasible plan: the running one continues to its rest


@dataclass(frozen=True)
class GeneratorConfig:
    """Parameters of one generator; defaults follow the paper and spec §5."""

    mode: Mode = Mode.RAPID
    input_period: float = 1.0 / 30.0  # nominal T_in [s]
    output_period: float = 1.0 / 200.0  # servo period [s]; rapid mode re-plans at this rate
    mu: float | None = None  # None = 0.999 precise / 0.5 rapid
    t_ref: float | None = None  # lambda normalisation period; None = input_period (spec §1.4)
    lookahead: int = 4  # precise: target queue depth the catch-up rule aims for
    max_queue: int = 50
    prediction_horizon: float | None = None  # None = one input period
    prediction_weight: float = 0.5
    prediction_points: int = 2  # predicted knots after the newest target (rapid: without predictor, held)
    hold_prediction: bool = False  # rapid mode: every horizon knot holds the prediction at `horizon`
    replan_every_tick: bool = True  # rapid mode: re-plan every output period (paper), or only on new input
    grid_latency: float | None = None  # rapid mode: knots at newest stamp + this + k spacing (None = receding)
    knot_spacing: float | None = None  # rapid mode: spacing of the receding-horizon knots; None = input_period
    inserted_weight: float = 1.0
    stale_periods: float = 2.0  # no prediction once the newest input is this many periods old
    use_jerk: bool = True
    jump_periods: float = 4.0  # a target farther than this many input periods at full speed gets a PTP move
    # rapid mode: knot targets farther than this fraction of what the limits let the robot cover by the
    # knot's time are pulled back into reach (None = off). Keeps the pursuit of a too-fast operator at the
    # limit instead of letting time scaling stretch (slow down) the whole plan.
    reach_fraction: float | None = None
    # Speed-adaptive smoothing (trajectory/adaptive.py, docs/generator.md; None = off, the paper's behaviour):
    # each sample goes through a One Euro filter, cutoff adaptive_min_cutoff + adaptive_beta * |speed| [Hz],
    # speed low-passed at adaptive_d_cutoff [Hz], before it becomes a knot target or reaches the predictor.
    adaptive_min_cutoff: float | None = None
    adaptive_beta: float = 0.0  # [Hz per rad/s]
    adaptive_d_cutoff: float = 1.0  # [Hz]
    # rapid mode: predicted knots lead the newest target by |v| / (|v| + lead_speed) of the predictor's lead
    # (per joint, v = One Euro's speed estimate [rad/s]): no extrapolation at rest, full lead when fast.
    lead_speed: float | None = None

    def __post_init__(self) -> None:
        if not self.input_period > 0 or not self.output_period > 0:
            raise ValueError("input_period and output_period must be > 0 s")
        if self.lookahead < 1 or self.max_queue < 1:
            raise ValueError("lookahead and max_queue must be >= 1")
        if not self.prediction_weight > 0 or not self.inserted_weight > 0:
            raise ValueError("prediction_weight and inserted_weight must be > 0")
        if self.reach_fraction is not None and not 0 < self.reach_fraction <= 1:
            raise ValueError("reach_fraction must be in (0, 1]")
        if self.adaptive_min_cutoff is not None and not self.adaptive_min_cutoff > 0:
            raise ValueError("adaptive_min_cutoff must be > 0 Hz (or None = off)")
        if not self.adaptive_beta >= 0 or not self.adaptive_d_cutoff > 0:
            raise ValueError("adaptive_beta must be >= 0 and adaptive_d_cutoff > 0 Hz")
        if self.lead_speed is not None and not self.lead_speed > 0:
            raise ValueError("lead_speed must be > 0 rad/s (or None = off)")

    @property
    def smoothing_mu(self) -> float:
        if self.mu is not None:
            return self.mu
        return 0.999 if self.mode is Mode.PRECISE else 0.5

    @property
    def reference_period(self) -> float:
        return self.t_ref if self.t_ref is not None else self.input_period

    @property
    def spacing(self) -> float:
        return self.knot_spacing if self.knot_spacing is not None else self.input_period

    @property
    def horizon(self) -> float:
        return self.prediction_horizon if self.prediction_horizon is not None else self.input_period


class OnlineGenerator(Follower):
    """Online UTTG generator (see module docstring). ``stats.plans`` counts re-plans."""

    def __init__(self, limits: JointLimits, config: GeneratorConfig, predictor: MotionPredictor | None = None) -> None:
        super().__init__(limits)
        self.config = config
        self.rejected_plans = 0
        self._plan: Trajectory | None = None
        self._queue: deque[tuple[float, FloatArray]] = deque()
        self._newest: tuple[float, FloatArray] | None = None
        self._newest_arrival = -np.inf
        self._fresh = False
        self._chasing = False  # the last rapid plan had targets pulled back into reach (reach_fraction)
        self._renewal = np.inf
        self._renewal_knot = np.inf
        self._last_plan_t = -np.inf
        self._hold: FloatArray | None = None
        self._move_target: FloatArray | None = None  # where the running quintic move stops (None: a spline runs)
        # One Euro on the samples (its output is used only when adaptive_min_cutoff is set; its speed estimate
        # also serves lead_speed), then the predictor; actuator groups share one (``use_input``)
        self.input: SampleInput = InputStage(
            OneEuroFilter(config.adaptive_min_cutoff or 1.0, config.adaptive_beta, config.adaptive_d_cutoff),
            predictor,
            smooth=config.adaptive_min_cutoff is not None,
            track_speed=config.lead_speed is not None,
        )

    @property
    def predictor(self) -> MotionPredictor | None:
        return self.input.predictor

    def use_input(self, source: SampleInput) -> None:
        """Read the samples from ``source`` (e.g. this group's columns of a stage shared by all groups)."""
        self.input = source

    # -- Follower hooks -------------------------------------------------------------------------
    def _reset(self, t: float, q: FloatArray) -> None:
        self._plan = None
        self._hold = q
        self._queue.clear()
        self._newest = None
        self._fresh = False
        self._chasing = False
        self._move_target = None
        self._renewal = np.inf
        self._last_plan_t = -np.inf
        self.input.reset()

    def _push(self, t: float, q: FloatArray) -> None:
        q = self.input.update(t, q)
        self._newest = (t, q)
        self._newest_arrival = max(self._last_time, t)  # the latest output time the generator has seen
        self._fresh = True
        if self.config.mode is Mode.PRECISE:
            if len(self._queue) >= self.config.max_queue:
                self._queue.popleft()
            self._queue.append((t, q))

    def _state(self, t: float) -> State:
        if self._hold is None:
            raise RuntimeError("call reset(t, q) with the robot's position before state()")
        if self._plan is None:
            if self._newest is None:
                zeros = np.zeros_like(self._hold)
                return self._hold.copy(), zeros, zeros.copy()
            self._start_with_ptp(t, self._hold, self._newest[1])
        if self.config.mode is Mode.PRECISE:
            self._advance_precise(t)
        else:
            self._advance_rapid(t)
        assert self._plan is not None  # the start-up move above
        return self._plan.state(t)

    def plan(self) -> GroupedPlan | None:
        columns = np.arange(self.num_joints)
        if self._plan is None:
            if self._hold is None:
                return None
            rest = np.zeros((1, 1, self.num_joints))
            rest[0, 0] = self._hold
            return [
                (
                    columns,
                    PiecewisePolynomial.from_pieces(np.array([self._last_time]), np.array([self._last_time]), rest),
                )
            ]
        return [(columns, self._plan.piecewise().since(self._last_time))]

    def skip_to(self, t: float) -> None:
        if self._renewal < t:  # the knot passed while the plan ran on: the next switch is at t
            self._renewal = float(t)

    # -- start-up ---------------------------------------------------------------------------------
    def _start_with_ptp(self, t: float, hold: FloatArray, newest: FloatArray) -> None:
        if self.config.mode is Mode.PRECISE:
            _, target = self._queue.popleft()
        else:
            target = newest
            self._fresh = False
        zeros = np.zeros_like(hold)
        self._move_to(t, hold, zeros, zeros, target)

    def _move_to(self, t: float, q: FloatArray, qd: FloatArray, qdd: FloatArray, target: FloatArray) -> None:
        """Synchronized quintic from the current state to ``target`` at rest; the mode loop resumes after it.

        When no quintic from the moving state fits the limits, the running plan finishes its stop first.
        """
        move = plan_ptp(t, q, target, self.limits, qd, qdd, min_duration=self.config.output_period)
        if move.max_ratio(self.limits) > 1.0 + 1e-6 or not self.limits.contains_range(*move.position_range(), q):
            assert self._plan is not None  # from rest (the start-up move) the rest-to-rest quintic always fits
            rest_time = self._plan.end_time
            rest_q = self._plan.state(rest_time)[0]
            then = plan_ptp(rest_time, rest_q, target, self.limits, min_duration=self.config.output_period)
            self._plan = ChainedTrajectory(self._plan, then)
        else:
            self._plan = move
        self._chasing = False  # the quintic ends exactly at the target
        self._move_target = target
        self._renewal = self._plan.end_time
        self._last_plan_t = t
        self.stats.plans += 1

    def _is_jump(self, q: FloatArray, target: FloatArray) -> bool:
        """A target that even full speed needs several input periods to reach: handled like the start-up move."""
        travel = float(np.max(np.abs(target - q) / self.limits.velocity))
        return travel > self.config.jump_periods * self.config.input_period

    # -- precise mode -----------------------------------------------------------------------------
    def _advance_precise(self, t: float) -> None:
        assert self._plan is not None  # _state starts one
        cfg = self.config
        while True:
            if self._renewal <= t:
                switch = self._renewal
                if not self._queue:
                    self._renewal = np.inf  # knot passed with nothing queued: run on to rest
                    return
            elif self._renewal == np.inf and self._queue:
                switch = t
            else:
                return
            q, qd, qdd = self._plan.state(switch)
            if self._is_jump(q, self._queue[0][1]):
                self._move_to(switch, q, qd, qdd, self._queue.popleft()[1])
                continue
            depth = len(self._queue)
            # Queue-depth servo: catch up when more than `lookahead` targets wait, ease off when fewer do.
            first = cfg.input_period * float(np.clip(cfg.lookahead / depth, 0.5, 2.0))
            n = min(depth, cfg.max_queue)
            targets = [self._queue[i][1] for i in range(n)]
            times = cast(FloatArray, switch + first + cfg.input_period * np.arange(n))
            weights: FloatArray = np.ones(n)
            for k in range(cfg.prediction_points):
                predicted = self._prediction(switch, self._queue[n - 1][0] + cfg.horizon + k * cfg.input_period)
                if predicted is None:
                    break
                targets.append(predicted)
                times = np.append(times, times[-1] + (cfg.horizon if k == 0 else cfg.input_period))
                weights = np.append(weights, cfg.prediction_weight)
            outcome = self._solve(PlanRequest(switch, q, qd, qdd, times, np.array(targets), weights))
            if outcome is PlanOutcome.KEPT:  # try again from the next output tick
                self._renewal = np.inf if switch >= self._plan.end_time else switch + cfg.output_period
                if self._renewal > t:
                    return
                continue
            self._queue.popleft()
            if outcome is PlanOutcome.SWITCHED:
                self._renewal = self._renewal_knot

    # -- rapid mode -------------------------------------------------------------------------------
    def _advance_rapid(self, t: float) -> None:
        """Receding horizon: knots at t + k T_in; the newest input (or its prediction) wins."""
        cfg = self.config
        if t < self._renewal:  # a quintic move runs: only a new target re-aims it (from its exact state, below)
            if not self._fresh or self._newest is None or self._move_target is None:
                return
            if np.array_equal(self._newest[1], self._move_target):
                return
            self._renewal = t
        if not self._fresh and (not cfg.replan_every_tick or t - self._last_plan_t < cfg.output_period - 1e-9):
            return
        self._fresh = False
        self._last_plan_t = t
        assert self._plan is not None and self._newest is not None  # _state starts a plan from an input
        newest = self._newest[1]
        if cfg.grid_latency is not None:
            # Knots on a grid anchored at the newest sample's arrival: between samples every re-plan sees the
            # same knots, so it nearly continues the previous plan instead of re-deciding it. Anchoring at the
            # arrival rather than the stamp keeps the plan's horizon whatever the transport delay; each knot's
            # target is still the operator at (knot - grid_latency) in the stamps' time, so a predictor
            # extrapolates across the delay and the hold-the-newest variant simply lags by it.
            anchor = self._newest_arrival
            grid = cast(FloatArray, anchor + cfg.grid_latency + cfg.spacing * np.arange(0, cfg.prediction_points + 2))
            grid = grid[grid - t >= cfg.output_period][: cfg.prediction_points + 1]
            if len(grid) == 0:
                if not self._chasing:
                    return
                # The grid has passed but a pulled-back plan stopped short: chase on a receding horizon.
                grid = cast(FloatArray, t + cfg.spacing * np.arange(1, cfg.prediction_points + 2))
            times = grid
        else:
            times = cast(FloatArray, t + cfg.spacing * np.arange(1, cfg.prediction_points + 2))
        targets: FloatArray = np.empty((len(times), self.num_joints))
        weights = np.ones(len(times))
        weights[1:] = cfg.prediction_weight
        for k, tk in enumerate(times):
            if cfg.grid_latency is not None:
                at = tk - cfg.grid_latency + (cfg.prediction_horizon or 0.0)
            elif cfg.hold_prediction:
                at = t + cfg.horizon
            else:
                at = tk + cfg.horizon - cfg.spacing
            predicted = self._prediction(t, at)
            if predicted is not None and cfg.lead_speed is not None:
                predicted = newest + lead_factor(self.input.speed, cfg.lead_speed) * (predicted - newest)
            targets[k] = newest if predicted is None else predicted
        q, qd, qdd = self._plan.state(t)
        if self._is_jump(q, newest):
            self._move_to(t, q, qd, qdd, newest)
            return
        if cfg.reach_fraction is not None:
            reachable = self._within_reach(q, qd, times - t, targets, cfg.reach_fraction)
            # A pulled-back plan stops short of the target: keep re-planning (every output period) until
            # the real targets are within reach again, even if no new input arrives.
            self._chasing = not np.array_equal(reachable, targets)
            self._fresh = self._fresh or self._chasing
            targets = reachable
        self._solve(PlanRequest(t, q, qd, qdd, times, targets, weights))

    def _within_reach(
        self, q: FloatArray, qd: FloatArray, horizon: FloatArray, targets: FloatArray, fraction: float
    ) -> FloatArray:
        """Clamp each knot target to ``fraction`` of the displacement reachable by its time.

        Reachable = accelerate at the acceleration limit from the current velocity up to the velocity limit
        (per direction). A spline through reachable knots needs little time scaling, so its first segment
        runs near the limits; the unclamped newest target returns at the next re-plan.
        """
        lim = self.limits
        return within_reach(
            c_floats(q), c_floats(qd), c_floats(horizon), c_floats(targets), fraction, lim.velocity, lim.acceleration
        )

    # -- shared -----------------------------------------------------------------------------------
    def _prediction(self, now: float, at: float) -> FloatArray | None:
        if self.input.predictor is None or self._newest is None:
            return None
        # Stale = no input *arrived* for a while (a constant transport delay is not staleness).
        if now - self._newest_arrival > self.config.stale_periods * self.config.input_period:
            return None
        predicted = self.input.predict(at, now)
        if predicted is None or not np.all(np.isfinite(predicted)):
            return None
        return self.limits.clip_position(predicted)[0]

    def _solve(self, request: PlanRequest) -> PlanOutcome:
        """Solve and switch to the new plan if it is within every limit.

        A plan that would overshoot a position limit is replaced by a synchronized quintic to the first
        target (which stops there) when that stays inside. Otherwise the running plan stays in charge: it
        is within the limits and ends at rest, so the output stays feasible whatever the input does, and
        the next re-plan starts from a later state.
        """
        cfg = self.config
        built = build_plan(
            request, self.limits, cfg.smoothing_mu, cfg.reference_period, cfg.inserted_weight, cfg.use_jerk
        )
        self.stats.plans += 1
        if built.feasible and built.in_range:
            self._plan = built.trajectory
            self._move_target = None
            self._renewal_knot = float(built.knot_times[0])
            return PlanOutcome.SWITCHED
        if built.feasible:
            move = plan_ptp(
                request.start_time,
                request.q,
                request.targets[0],
                self.limits,
                request.qd,
                request.qdd,
                min_duration=cfg.output_period,
            )
            if move.max_ratio(self.limits) <= 1.0 + 1e-6 and self.limits.contains_range(
                *move.position_range(), request.q
            ):
                self._plan = move
                self._move_target = request.targets[0]
                self._renewal = move.end_time
                return PlanOutcome.MOVED
        self.rejected_plans += 1
        return PlanOutcome.KEPT
