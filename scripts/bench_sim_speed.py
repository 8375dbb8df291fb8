"""Simulation speed of the MuJoCo envs: simulated seconds per wall-clock second (real-time factor).

    uv run python scripts/bench_sim_speed.py [--input recordings.npz] [--seconds 8] [--json out.json]

Cases: ALOHA physics only with commands at 50 / 200 / 500 Hz, ALOHA with one 640x480 camera rendered at 50 fps,
Franka physics only at 200 Hz. Commands are the first recorded episode of ``--input`` when given (held at
50 Hz, or linearly interpolated at higher rates), else a smooth synthetic joint motion around the home pose.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import uttg_collect.envs  # noqa: F401  (headless GL backend before mujoco)
from uttg_collect.envs import make_env
from uttg_collect.envs.rendering import RenderConfig


def synthetic_command(home: np.ndarray, amplitude: float = 0.15) -> Callable[[float], np.ndarray]:
    phases = np.linspace(0.0, np.pi, home.size)

    def command(t: float) -> np.ndarray:
        return home + amplitude * np.sin(2 * np.pi * 0.5 * t + phases)

    return command


def recorded_command(path: Path) -> Callable[[float], np.ndarray]:
    from uttg_collect.evaluation.success import load_recordings

    rec = load_recordings(path)[0]

    def command(t: float) -> np.ndarray:
        return np.array([np.interp(t, rec.t, rec.actions[:, j]) for j in range(rec.actions.shape[1])])

    return command


def measure(
    env_name: str,
    rate: float,
    seconds: float,
    camera: str | None,
    fps: float,
    command_source: Path | None,
    size: tuple[int, int],
    geom_groups: tuple[int, ...] | None = None,
) -> dict[str, float]:
    cameras = [camera] if camera else None
    config = RenderConfig(width=size[0], height=size[1], geom_groups=geom_groups)
    with make_env(env_name, cameras=cameras, render=config) as env:
        env.reset(seed=0, render=False)
        use_recording = command_source is not None and env_name.startswith("aloha")
        command = recorded_command(command_source) if use_recording else synthetic_command(env.home_action)
        ticks = np.arange(int(round(seconds * rate))) / rate
        commands = [command(t) for t in ticks]  # not timed: the method's cost is not the sim's
        frame_period, next_frame, frames = 1.0 / fps, 0.0, 0
        started = time.perf_counter()
        for k, q in enumerate(commands):
            env.step_until((k + 1) / rate, q)
            if camera and env.time + 1e-9 >= next_frame:
                env.render()
                frames += 1
                next_frame += frame_period
        wall = time.perf_counter() - started
    return {"sim_s": env.time, "wall_s": wall, "realtime_factor": env.time / wall, "frames": frames}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", type=Path, default=None, help="recordings .npz for ALOHA commands")
    parser.add_argument("--seconds", type=float, default=8.0, help="simulated seconds per case")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args()
    cases = [
        ("aloha physics, 50 Hz commands", "aloha_transfer_cube", 50.0, None, None),
        ("aloha physics, 200 Hz commands", "aloha_transfer_cube", 200.0, None, None),
        ("aloha physics, 500 Hz commands", "aloha_transfer_cube", 500.0, None, None),
        ("aloha 50 Hz + top 640x480 @ 50 fps", "aloha_transfer_cube", 50.0, "top", None),
        ("aloha 200 Hz + top 640x480 @ 50 fps", "aloha_transfer_cube", 200.0, "top", None),
        ("franka physics, 200 Hz commands", "franka_pick_cube", 200.0, None, None),
        ("franka 200 Hz + front 640x480 @ 50 fps", "franka_pick_cube", 200.0, "front", None),
        ("franka ... low-poly (geom groups 0,1,3)", "franka_pick_cube", 200.0, "front", (0, 1, 3)),
    ]
    results = {}
    print(f"{'case':<42} {'sim s':>6} {'wall s':>7} {'x real time':>12}")
    for label, env_name, rate, camera, groups in cases:
        r = measure(env_name, rate, args.seconds, camera, 50.0, args.input, (640, 480), groups)
        results[label] = r
        print(f"{label:<42} {r['sim_s']:>6.2f} {r['wall_s']:>7.2f} {r['realtime_factor']:>12.1f}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
