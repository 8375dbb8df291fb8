"""Stream a recorded ``.npz`` over UDP as pose datagrams, so the pose-stream path runs without a headset.

    uv run python scripts/send_pose_stream.py RECORDING.npz [--episode 0] [--rate 30] [--port 5005]
    uv run uttg-record --source.type pose_stream --source.port 5005        # in another terminal

Accepted recordings: pose streams (``timestamp`` (N,), ``pose`` (N, E, 4, 4) [, ``gripper`` (N, G)]), the
``meta/uttg/episodes/episode_*.npz`` records of ``uttg-record`` (``input_pose``/``input_gripper``), or joint
streams (``action`` (N, A), e.g. the ALOHA human recordings) turned into TCP poses with ``--robot``'s FK.
Datagrams follow ``uttg_collect.sources.pose_codec``; with ``--secret-file`` every one is HMAC-signed (needed
when the receiver binds a non-loopback address). Sequence numbers start at the current time in microseconds,
so a restarted sender is never taken for a replay.
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path

import numpy as np

from uttg_collect.sources.pose_codec import encode


def load_poses(path: Path, episode: int, robot: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(t (N,), poses (N, E, 4, 4), gripper (N, G) or None)`` of one episode of ``path``."""
    with np.load(path) as npz:
        data = {k: npz[k] for k in npz.files}
    if "input_pose" in data:  # an uttg-record episode record
        ok = np.all(np.isfinite(data["input_pose"]), axis=(1, 2, 3))
        t = data["input_stamp"][ok]
        return t - t[0], data["input_pose"][ok], data.get("input_gripper", np.zeros((len(ok), 0)))[ok]
    ids = data.get("episode_index")
    mask = np.ones(len(data.get("pose", data.get("action"))), bool) if ids is None else ids == np.unique(ids)[episode]
    if "pose" in data:
        t = data["timestamp"][mask].astype(float)
        grip = data["gripper"][mask] if "gripper" in data else None
        poses = data["pose"][mask]
        return t - t[0], poses if poses.ndim == 4 else poses[:, None], grip
    if "action" in data:
        from uttg_collect.kinematics import load_robot
        from uttg_collect.kinematics.fk import ForwardKinematics

        config = load_robot(robot)
        actions = data["action"][mask].astype(float)
        t = data["timestamp"][mask].astype(float) if "timestamp" in data else np.arange(len(actions)) / 50.0
        poses = ForwardKinematics(config).from_action(actions)
        return t - t[0], poses, actions[:, list(config.gripper_indices)]
    raise SystemExit(f"{path}: no 'pose', 'input_pose' or 'action' array (keys: {sorted(data)})")


def resample(t: np.ndarray, rate: float | None) -> np.ndarray:
    """Indices of the samples a sender polling at ``rate`` would send (all when None)."""
    if not rate:
        return np.arange(len(t))
    stamps = np.arange(0.0, t[-1] + 1e-9, 1.0 / rate)
    return np.searchsorted(t, stamps + 1e-9, side="right") - 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--episode", type=int, default=0, help="episode position in the file (0-based)")
    parser.add_argument("--robot", default="aloha", help="robot for joint recordings (FK to TCP poses)")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=5005)
    parser.add_argument("--rate", type=float, default=None, help="send rate [Hz]; default: the recording's")
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--secret-file", type=Path, default=None, help="sign every datagram (HMAC-SHA256)")
    parser.add_argument("--loop", action="store_true", help="start over at the end")
    args = parser.parse_args(argv)
    secret = args.secret_file.read_bytes().strip() if args.secret_file else None
    t, poses, gripper = load_poses(args.recording, args.episode, args.robot)
    index = resample(t, args.rate)
    sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET, socket.SOCK_DGRAM)
    seq = time.time_ns() // 1000
    print(
        f"sending {len(index)} poses ({poses.shape[1]} per datagram) to udp://{args.host}:{args.port}"
        f"{' signed' if secret else ''}; Ctrl-C to stop",
        file=sys.stderr,
    )
    try:
        while True:
            start = time.perf_counter()
            for k, i in enumerate(index):
                stamp = (t[i] if args.rate is None else k / args.rate) / args.speed
                delay = start + stamp - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                grip = None if gripper is None or gripper.shape[1] == 0 else gripper[i]
                sock.sendto(encode(seq, time.monotonic(), poses[i], grip, secret), (args.host, args.port))
                seq += 1
            if not args.loop:
                return 0
    except KeyboardInterrupt:
        return 0
    finally:
        sock.close()


if __name__ == "__main__":
    sys.exit(main())
