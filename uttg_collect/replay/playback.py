"""Play a fixed command sequence into a sim, sampled like the recorder samples it.

The loop is the recorder's tick (:mod:`uttg_collect.pipeline.episode_loop`) minus the command pipeline: at output tick
``t_k = k / f_out`` the command ``q_k`` is set, every dataset frame in ``[t_k, t_k+1)`` is taken at its own
instant (measured joints, the command in force, a render snapshot), then the physics runs to ``t_k+1``. So
playing back the recorded output-rate command stream reproduces the recorded frames up to float32 rounding.

Recorded ``action`` columns are at the dataset fps only; :func:`action_commands` turns them back into an
output-rate stream either by linear interpolation between frames (default: the recorder's command was a
smooth trajectory through those samples) or by holding each frame's action (what ``lerobot-replay`` sends).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

import uttg_collect.envs  # noqa: F401  (selects the headless GL backend before MuJoCo is imported)
from uttg_collect.pipeline.frame_pipe import FramePipe, FrameSnapshot
from uttg_collect.pipeline.frames import FrameSchedule, FrameSink

if TYPE_CHECKING:
    from uttg_collect.envs.rendering import RenderConfig
    from uttg_collect.envs.sim_env import MujocoTaskEnv

#: render frames the playback may run ahead of the render thread
QUEUE_FRAMES = 25


@dataclass(frozen=True)
class PlaybackOutcome:
    frames: int
    success: bool
    max_reward: float
    reason: str | None  # why the sim stopped early (unstable), else None
    sim_s: float


def action_commands(
    actions: np.ndarray, fps: float, rate_out: float, n_ticks: int, interpolate: bool = True
) -> np.ndarray:
    """Output-rate commands ``(n_ticks, A)`` from per-frame actions ``(F, A)`` (see module docstring)."""
    actions = np.asarray(actions, dtype=float)
    frame_t = np.arange(len(actions)) / fps
    ticks = np.arange(n_ticks) / rate_out
    if interpolate:
        return np.column_stack([np.interp(ticks, frame_t, actions[:, j]) for j in range(actions.shape[1])])
    index = np.clip(np.searchsorted(frame_t, ticks + 1e-9, side="right") - 1, 0, len(actions) - 1)
    return actions[index]


def play_commands(
    env: MujocoTaskEnv,
    commands: np.ndarray,
    rate_out: float,
    fps: float,
    n_frames: int,
    sink: FrameSink,
    cameras: Sequence[str] = (),
    render_config: RenderConfig | None = None,
) -> PlaybackOutcome:
    """Send ``commands[k]`` at ``k / rate_out`` to ``env`` (already reset); frames go to ``sink``."""
    dt = 1.0 / rate_out
    schedule = FrameSchedule(fps, max_frames=n_frames)
    pipe = FramePipe(env.model, tuple(cameras), render_config, sink, maxsize=QUEUE_FRAMES)
    reason = None
    try:
        for k, q in enumerate(commands):
            env.set_command(q)
            applied = env.command
            t_next = (k + 1) * dt
            for n, tf in schedule.due(t_next):
                env.advance_to(tf)
                measured = env.observe(render=False).qpos
                pipe.put(FrameSnapshot(n, tf, env.data.qpos.copy(), measured, applied))
            status = env.advance_to(t_next)
            if status.done:
                reason = status.reason
                break
    except BaseException:
        with contextlib.suppress(BaseException):
            pipe.close()
        raise
    pipe.close()
    status = env.status()
    return PlaybackOutcome(
        frames=pipe.frames,
        success=bool(status.success),
        max_reward=float(status.max_reward),
        reason=reason,
        sim_s=float(env.time),
    )
