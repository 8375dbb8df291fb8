"""The small pieces of replay and evaluation, without a sim or a dataset."""

from __future__ import annotations

import numpy as np

from uttg_collect.replay.deviation import trajectory_deviation
from uttg_collect.replay.episode_quality import EpisodeQuality
from uttg_collect.replay.outliers import FlagRules, flag_episodes, robust_scale
from uttg_collect.replay.playback import action_commands
from uttg_collect.replay.recorded_input import InputRows, resample_rows


def _quality(index: int, jerk: float, success: bool | None = True) -> EpisodeQuality:
    return EpisodeQuality(index, {"action_mav": 4.0, "action_jerk_rms": jerk, "success": success})


def test_robust_z_flags_only_the_rough_side() -> None:
    episodes = [_quality(i, j) for i, j in enumerate([100, 110, 95, 105, 5000, 10])]
    flags, scales = flag_episodes(episodes, FlagRules())
    assert list(flags) == [4] and "jerk RMS outlier" in flags[4][0]
    assert scales["action_jerk_rms"].z[5] < -3.5  # much smoother: not a defect


def test_mad_floor_keeps_uniform_datasets_quiet() -> None:
    scale = robust_scale({0: 100.0, 1: 100.1, 2: 130.0}, "action_jerk_rms", 3.5)
    assert scale is not None and scale.z[2] < 3.5 and scale.limit > 130
    assert robust_scale({0: 1.0, 1: 2.0}, "k", 3.5) is None  # too few episodes


def test_a_rough_episode_does_not_widen_its_own_yardstick() -> None:
    """Three episodes: against all three the MAD is the smaller of the two normal ones' deviations (0.26 in
    log units here) and an episode twice as rough scores z 1.8; against the other two it scores 4.2."""
    scale = robust_scale({0: 107.2, 1: 139.5, 2: 280.7}, "action_jerk_rms", 3.5)
    assert scale is not None
    assert scale.z[2] > 3.5 and scale.z[0] < 0 and scale.z[1] < 3.5
    assert scale.others_median[2] == np.exp(np.mean(np.log([107.2, 139.5])))
    assert 139.5 < scale.limit < 280.7  # the roughest episode's threshold, against the others


def test_failed_and_unreadable_episodes_are_flagged_unless_kept() -> None:
    episodes = [_quality(0, 100), _quality(1, 100, success=False), EpisodeQuality(2, readable=False, problems=["x"])]
    assert sorted(flag_episodes(episodes, FlagRules())[0]) == [1, 2]
    assert sorted(flag_episodes(episodes, FlagRules(flag_failed=False))[0]) == [2]


def test_action_commands_interpolate_or_hold() -> None:
    actions = np.array([[0.0], [1.0], [2.0]])
    linear = action_commands(actions, fps=10, rate_out=40, n_ticks=12)
    held = action_commands(actions, fps=10, rate_out=40, n_ticks=12, interpolate=False)
    assert np.allclose(linear[:5, 0], [0, 0.25, 0.5, 0.75, 1.0]) and linear[-1, 0] == 2.0
    assert np.allclose(held[:5, 0], [0, 0, 0, 0, 1.0])


def test_resample_rows_keeps_each_samples_delay() -> None:
    stamps = np.arange(0, 1.0, 0.02)
    rows = InputRows("joints", stamps, stamps + 0.03, q=stamps[:, None].copy())
    slow = resample_rows(rows, 10.0)
    assert np.allclose(slow.stamps, np.arange(0, 0.99, 0.1))
    assert np.allclose(slow.arrivals - slow.stamps, 0.03)
    assert np.allclose(slow.q[:, 0], slow.stamps)  # the newest sample at each poll


def test_deviation_per_joint_and_arm() -> None:
    recorded = np.zeros((10, 3))
    replayed = recorded.copy()
    replayed[:, 1] = 0.01
    replayed[:, 2] = 0.5  # a gripper far off: not in the arm figures
    dev = trajectory_deviation(replayed[:8], recorded, ["a", "b", "gripper"], arm=[0, 1])
    assert dev["frames_compared"] == 8 and dev["per_joint"]["b"]["max"] == 0.01
    assert dev["max_arm"] == 0.01 and dev["worst_arm_joint"] == "b"
