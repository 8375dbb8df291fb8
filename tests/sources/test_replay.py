"""The replay source: .npz streams and LeRobot datasets' action column, at a chosen rate, delay and jitter."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.pipeline.source_factory import build_source
from uttg_collect.sources.base import EpisodeContext, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.configs import ReplaySourceConfig

NAMES = tuple(f"j{i}" for i in range(14))


def _npz(path, episodes: int = 2, n: int = 100, fps: float = 50.0):
    t = np.tile(np.arange(n) / fps, episodes)
    action = np.concatenate([np.outer(np.arange(n), np.full(14, 0.01)) + e for e in range(episodes)])
    np.savez(
        path,
        timestamp=t.astype(np.float32),
        action=action.astype(np.float32),
        episode_index=np.repeat(np.arange(episodes), n),
        episodes=np.arange(episodes),
        initial_cube_pose=np.array([[0.1 * (e + 1), 0.5, 0.05, 1, 0, 0, 0] for e in range(episodes)]),
        fps=fps,
    )
    return path


def _open(source):
    source.open(SourceContext(NAMES, np.zeros(14), 2, (6, 13)))
    return source


def _drain(source, until: float, step: float = 0.005) -> list:
    out, t = [], 0.0
    while t <= until:
        out += source.poll(t)
        t += step
    return out


def test_npz_replay_rate_delay_and_scene(tmp_path) -> None:
    source = _open(
        build_source(ReplaySourceConfig(path=str(_npz(tmp_path / "rec.npz")), rate_hz=20.0, delay_ms=30.0), "aloha")
    )
    assert source.nominal_rate == 20.0 and not source.live
    assert source.initial_scene(1)["cube_pose"][0] == pytest.approx(0.2)
    assert source.initial_scene(2)["cube_pose"][0] == pytest.approx(0.1)  # episodes cycle
    source.start_episode(EpisodeContext(1, 1, scene=None))
    samples = _drain(source, 3.0)
    assert source.finished()
    stamps = np.array([s.t for s in samples])
    assert np.allclose(np.diff(stamps), 0.05)
    assert all(s.t_arrival == pytest.approx(s.t + 0.03) for s in samples)
    assert samples[0].q[0] == pytest.approx(1.0)  # recorded episode 1 starts at 1.0
    # a device polled at 20 Hz delivers the newest 50 Hz sample at each poll
    assert samples[3].q[0] == pytest.approx(1.0 + 0.01 * 7, abs=1e-6)


def test_jitter_is_reproducible_per_seed(tmp_path) -> None:
    path = str(_npz(tmp_path / "rec.npz"))
    arrivals = []
    for _ in range(2):
        source = _open(build_source(ReplaySourceConfig(path=path, jitter_ms=10.0), "aloha"))
        source.start_episode(EpisodeContext(0, 7, scene=None))
        arrivals.append([s.t_arrival for s in _drain(source, 3.0)])
    assert arrivals[0] == arrivals[1] and len(arrivals[0]) == 100


def test_bad_recordings_say_what_is_wrong(tmp_path) -> None:
    with pytest.raises(SourceStartError, match="does not exist"):
        build_source(ReplaySourceConfig(path=str(tmp_path / "missing.npz")), "aloha")
    np.savez(tmp_path / "narrow.npz", timestamp=np.arange(20) / 50.0, action=np.zeros((20, 8)))
    source = build_source(ReplaySourceConfig(path=str(tmp_path / "narrow.npz")), "aloha")
    with pytest.raises(SourceConfigError, match="8"):
        _open(source)
    with pytest.raises(SourceConfigError, match="exactly one"):
        build_source(ReplaySourceConfig(), "aloha")
    with pytest.raises(SourceConfigError, match="episodes"):
        build_source(ReplaySourceConfig(path=str(_npz(tmp_path / "r.npz")), episodes=[5]), "aloha")


def test_lerobot_dataset_action_column_with_recorded_scene(tmp_path) -> None:
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.pipeline.frames import Frame

    root = tmp_path / "ds"
    recorder = DatasetRecorder(DatasetSpec("local/replay_src", root, 25, "aloha", NAMES, (), 48, 64, "task"))
    for episode in range(2):
        for n in range(30):
            recorder.add_frame(Frame(n, n / 25, np.zeros(14), np.full(14, episode + n / 100.0), {}))
        recorder.save_episode(
            {"scene": {"seed": episode, "cube_pose": [0.05 * episode, 0.5, 0.05, 1, 0, 0, 0]}},
            {"frame_t": np.arange(30) / 25},
        )
    recorder.close()
    source = _open(build_source(ReplaySourceConfig(repo_id="local/replay_src", root=str(root)), "aloha"))
    assert source.nominal_rate == pytest.approx(25.0)
    assert source.initial_scene(1)["cube_pose"][0] == pytest.approx(0.05)
    source.start_episode(EpisodeContext(1, 1, scene=None))
    samples = _drain(source, 2.0)
    assert len(samples) == 30 and samples[10].q[3] == pytest.approx(1.10, abs=1e-6)
