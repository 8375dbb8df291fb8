"""Input conditions: presets, flag contradictions, and what the degraded streams hold."""

import dataclasses

import numpy as np
import pytest

from uttg_collect.errors import UttgError
from uttg_collect.evaluation.conditions import PRESETS, ConditionError, parse_loss, resolve_condition
from uttg_collect.evaluation.conditions.network import Jitter
from uttg_collect.evaluation.conditions.streams import interpolate_poses, joint_condition_inputs, perturb_poses
from uttg_collect.evaluation.recording import Episode
from uttg_collect.evaluation.stream import reference_at, resample


def episodes(n=2, seconds=6.0, rate=50.0, joints=3):
    t = np.arange(0, seconds, 1 / rate)
    return [Episode(k, t, np.column_stack([np.sin(0.7 * t + j + k) for j in range(joints)])) for k in range(n)]


def test_every_preset_resolves_and_clean_is_the_original_path():
    for name in PRESETS:
        assert resolve_condition(name).name == name
    assert resolve_condition("clean").is_clean
    assert resolve_condition("clean", delay_s=0.08).is_clean  # Fig. 7's transport delay keeps the clean path
    assert not resolve_condition("clean", noise_mrad=1.0).is_clean
    assert not resolve_condition("leader-usb").is_clean


@pytest.mark.parametrize(
    ("name", "overrides", "message"),
    [
        ("wifi", {}, "choose from clean, leader-usb"),
        ("leader-usb", {"noise_mm": 1.0}, "--noise-mm applies to poses"),
        ("clean", {"noise_deg": 1.0}, "choose a pose condition"),
        ("phone-wifi", {"noise_mrad": 2.0}, "choose a joint condition"),
        ("phone-wifi", {"loss": 0.9, "loss_burst": 1.0}, "longer bursts"),
        ("vr-wifi", {"stamps": "ntp"}, "sender, arrival or device"),
        ("phone-wifi", {"reader": "every"}, "reader 'every' with arrival stamps"),
        ("phone-wifi", {"stamps": "device", "reader": "all"}, "newest or every"),
    ],
)
def test_bad_conditions_say_what_to_do(name, overrides, message):
    with pytest.raises(ConditionError, match=message) as info:
        resolve_condition(name, **overrides)
    assert isinstance(info.value, UttgError)


def test_parse_loss():
    assert parse_loss("0.01:4") == (0.01, 4.0)
    assert parse_loss("0.02") == (0.02, 1.0)
    with pytest.raises(ConditionError, match="RATE:BURST"):
        parse_loss("often")


def test_noise_free_joint_condition_is_the_resampled_recording():
    eps = episodes()
    cond = dataclasses.replace(resolve_condition("leader-usb"), read_s=0.0, delay_s=0.0)
    inputs, truths = joint_condition_inputs(eps, cond, 25.0, np.arange(3))
    for ep in eps:
        ref = resample(ep.times, ep.values, 25.0)
        assert np.array_equal(inputs[ep.index].stamps, ref.stamps)
        assert np.array_equal(inputs[ep.index].values, ref.values)
        assert np.array_equal(truths[ep.index][0], ref.stamps)


def test_arrival_stamps_are_scored_at_the_true_instants():
    eps = episodes(n=1)
    cond = resolve_condition(
        "leader-usb",
        stamps="arrival",
        delay_s=0.08,
        jitter=Jitter("uniform", width_s=0.004),
        loss=0.05,
        loss_burst=2.0,
        seed=3,
    )
    inputs, truths = joint_condition_inputs(eps, cond, 25.0, np.arange(3))
    stream, (tau, truth) = inputs[0], truths[0]
    assert np.allclose(tau, np.arange(len(tau)) / 25.0)  # every sent sample, lost or not, at its true instant
    assert np.allclose(truth, reference_at(eps[0].times, eps[0].values, tau))
    assert len(stream.stamps) < len(tau)  # losses (TCP: held back and merged) thin the stream
    assert np.array_equal(stream.stamps, stream.arrivals) and np.all(np.diff(stream.stamps) > 0)
    assert stream.stamps[0] >= 0.08


def test_joint_noise_is_seeded_gaussian_on_the_chosen_joints_only():
    eps = episodes(n=1, seconds=40.0)
    cond = resolve_condition("leader-usb", noise_mrad=2.0, read_s=0.0, seed=5)
    a, _ = joint_condition_inputs(eps, cond, 50.0, np.array([0, 2]))
    b, _ = joint_condition_inputs(eps, cond, 50.0, np.array([0, 2]))
    c, _ = joint_condition_inputs(eps, dataclasses.replace(cond, seed=6), 50.0, np.array([0, 2]))
    clean = resample(eps[0].times, eps[0].values, 50.0).values
    noise = a[0].values - clean
    assert np.array_equal(a[0].values, b[0].values) and not np.array_equal(a[0].values, c[0].values)
    assert np.all(noise[:, 1] == 0)
    assert noise[:, [0, 2]].std() == pytest.approx(0.002, rel=0.05)


def test_pose_interpolation_and_noise():
    from scipy.spatial.transform import Rotation

    times = np.array([0.0, 1.0])
    poses = np.tile(np.eye(4), (2, 1, 1, 1))
    poses[1, 0, :3, :3] = Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix()
    poses[1, 0, :3, 3] = [0.1, 0, 0]
    mid = interpolate_poses(times, poses, np.array([0.5]))[0, 0]
    assert mid[:3, 3] == pytest.approx([0.05, 0, 0])
    assert Rotation.from_matrix(mid[:3, :3]).as_rotvec() == pytest.approx([0, 0, np.pi / 4])
    cond = resolve_condition("phone-wifi", noise_mm=1.0, noise_deg=0.3)
    many = np.tile(np.eye(4), (20_000, 1, 1, 1))
    noisy = perturb_poses(many, cond, np.random.default_rng(0))
    assert noisy[:, 0, :3, 3].std(axis=0) == pytest.approx([0.001] * 3, rel=0.05)
    angles = np.rad2deg(Rotation.from_matrix(noisy[:, 0, :3, :3]).as_rotvec())
    assert angles.std(axis=0) == pytest.approx([0.3] * 3, rel=0.05)
    assert np.allclose(np.linalg.det(noisy[:, 0, :3, :3]), 1.0)


def test_a_retransmission_stalls_the_stream_then_the_newest_sample_gets_through():
    from uttg_collect.evaluation.conditions.streams import timing

    cond = resolve_condition("phone-wifi", jitter=Jitter(), delay_s=0.005)
    tau = np.arange(12) / 30.0
    for seed in range(200):  # the first seeded draw with a loss, then checked exactly
        tm = timing(dataclasses.replace(cond, loss=0.1, loss_burst=1.0), tau, np.random.default_rng(seed))
        if not tm.kept.all():
            break
    first = int(np.flatnonzero(~tm.kept)[0])  # the lost message: everything before it came on time
    stall = tm.arrivals[first]
    merged = np.flatnonzero(np.isclose(tm.arrivals, stall))
    assert tm.kept[merged[-1]] and not tm.kept[merged[:-1]].any()  # one message: the newest of the group
    assert stall == pytest.approx(tau[first] + 0.005 + cond.retransmit_s)
    assert np.all(np.diff(tm.stamps[tm.kept]) > 0)


def _wifi_timing(name: str, seed: int = 0, **overrides):
    from uttg_collect.evaluation.conditions.streams import device_times, timing

    cond = resolve_condition(name, seed=seed, **overrides)
    tau = device_times(0.0, 60.0, cond.rate or 30.0)
    return cond, tau, timing(cond, tau, np.random.default_rng(seed))


def test_device_stamps_undo_the_wifi_delay_that_arrival_stamps_carry():
    _, tau, arrival = _wifi_timing("vr-wifi", stamps="arrival")
    _, _, device = _wifi_timing("vr-wifi", stamps="device", reader="every")
    k = arrival.kept
    assert np.median(arrival.stamps[k] - tau[k]) > 0.005  # the link's ~7 ms median delay, in every stamp
    assert device.offset_error is not None and device.kept.all()  # every message read, all synced
    assert np.abs(device.offset_error).max() < 0.002  # the 2 ms, from the ping/pong exchanges only
    error = device.stamps - tau
    assert np.percentile(np.abs(error), 99) < 0.002
    assert np.all(device.stamps <= device.arrivals) and np.all(np.diff(device.stamps) > 0)


def test_device_stamps_do_not_depend_on_the_true_offset(monkeypatch):
    from uttg_collect.evaluation.conditions import clock

    _, _, a = _wifi_timing("phone-wifi", seed=4, stamps="device")
    monkeypatch.setattr(clock, "TRUE_OFFSET_S", -98765.4321)  # the estimator must find whatever it is
    _, _, b = _wifi_timing("phone-wifi", seed=4, stamps="device")
    assert np.array_equal(a.kept, b.kept)
    np.testing.assert_allclose(a.stamps[a.kept], b.stamps[b.kept], atol=1e-8)


def test_poses_before_the_first_pong_are_dropped():
    from uttg_collect.evaluation.conditions.clock import CONNECT_LEAD_S

    _, tau, got = _wifi_timing("phone-wifi", stamps="device", reader="every", delay_s=0.6)
    first_pong = -CONNECT_LEAD_S + 1.2  # connect, then >= 0.6 s each way
    assert got.arrivals[0] < first_pong
    assert not got.kept[got.arrivals < first_pong].any()
    assert got.kept[got.arrivals > first_pong + 0.5].all()
