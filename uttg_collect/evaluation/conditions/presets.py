"""Named input conditions for ``uttg-evaluate stream``, and the flags that override them.

A condition says how the operator's true motion reaches the method: which space (joints straight from a
leader arm, or end-effector poses solved through IK), at which rate, with which noise, delay, loss and
time stamps. Where each number comes from is in docs/benchmarks.md ("Input conditions").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal, TypedDict

from uttg_collect.errors import ConfigError
from uttg_collect.evaluation.conditions.network import Jitter


class ConditionError(ConfigError):
    """An unknown condition name or flags that contradict the condition; the message says what to give."""


@dataclass(frozen=True)
class Condition:
    """How the methods see the operator. Times in seconds, noise as per-axis standard deviations."""

    name: str
    space: Literal["joint", "pose"]
    rate: float | None = None  # device rate [Hz]; None = --rate-in
    stamps: Literal["sender", "arrival", "device"] = (
        # "sender": the device's sample time; "arrival": the reader's clock on receipt; "device": the
        # device's own clock mapped by the clock handshake over the same link (``clock.py``, the WebXR source)
        "sender"
    )
    # "newest": messages released together reach the reader as one (LeRobot's phone keeps the newest pose);
    # "every": every message is read (the WebXR source); needs stamps that tell them apart (not "arrival")
    reader: Literal["newest", "every"] = "newest"
    noise_mrad: float = 0.0  # joint: Gaussian, per joint
    noise_mm: float = 0.0  # pose: Gaussian, per position axis
    noise_deg: float = 0.0  # pose: Gaussian rotation vector, per axis
    read_s: float = 0.0  # sender stamp error: the value is latched uniformly in [stamp - read_s, stamp]
    delay_s: float = 0.0  # constant delay from sample to reader (processing + transport)
    jitter: Jitter = field(default_factory=Jitter)  # random extra delay
    loss: float = 0.0  # stationary loss rate (Gilbert–Elliott)
    loss_burst: float = 1.0  # mean burst length [messages]
    transport: Literal["tcp", "udp"] = "tcp"  # tcp: a WebSocket, in order; udp: datagrams
    retransmit_s: float = 0.2  # tcp: a lost segment comes back after Linux's minimum RTO
    outlier_rate: float = 0.0  # pose: probability a sample is a tracking-loss outlier
    outlier_mm: float = 0.0  # its position jump
    outlier_deg: float = 0.0  # its rotation jump
    seed: int = 0

    @property
    def is_clean(self) -> bool:
        """The recording's own samples at sender stamps, at most delayed: the benchmark's original path."""
        return dataclasses.replace(self, name="clean", delay_s=0.0, seed=0) == CLEAN


CLEAN = Condition("clean", "joint")


class Network(TypedDict):
    """The network fields of a :class:`Condition`, shared by presets that use the same link."""

    stamps: Literal["sender", "arrival", "device"]
    delay_s: float
    jitter: Jitter
    loss: float
    loss_burst: float
    transport: Literal["tcp", "udp"]


#: network model of the Wi-Fi conditions (WebSocket over Wi-Fi, docs/benchmarks.md)
WIFI = Network(
    stamps="arrival",
    delay_s=0.0,
    jitter=Jitter("lognormal", median_s=0.007, p99_s=0.060),
    loss=0.01,
    loss_burst=4.0,
    transport="tcp",
)

PRESETS: dict[str, Condition] = {
    "clean": CLEAN,
    "leader-usb": Condition("leader-usb", "joint", stamps="sender", read_s=0.0010, delay_s=0.0010),
    "phone-wifi": Condition("phone-wifi", "pose", rate=30.0, noise_mm=1.0, noise_deg=0.3, **WIFI),
    "vr-wifi": Condition("vr-wifi", "pose", rate=72.0, noise_mm=0.5, noise_deg=0.1, **WIFI),
    "vision-hand": Condition(
        "vision-hand",
        "pose",
        rate=30.0,
        stamps="arrival",
        noise_mm=5.0,
        noise_deg=2.0,
        delay_s=0.030,
        jitter=Jitter("lognormal", median_s=0.003, p99_s=0.015),
        outlier_rate=0.01,
        outlier_mm=30.0,
        outlier_deg=15.0,
    ),
}

JOINT_ONLY = ("noise_mrad",)
POSE_ONLY = ("noise_mm", "noise_deg")


def resolve_condition(name: str, **overrides) -> Condition:
    """Preset ``name`` with the given fields replaced (``None`` = keep the preset's), checked for contradictions."""
    if name not in PRESETS:
        raise ConditionError(f"--condition {name!r} is not a condition; choose from {', '.join(PRESETS)}")
    base = PRESETS[name]
    given = {k: v for k, v in overrides.items() if v is not None}
    wrong = [k for k in given if k in (POSE_ONLY if base.space == "joint" else JOINT_ONLY)]
    if wrong:
        flags = ", ".join("--" + k.replace("_", "-") for k in wrong)
        other = (
            "a pose condition (phone-wifi, vr-wifi, vision-hand)"
            if base.space == "joint"
            else ("a joint condition (clean, leader-usb)")
        )
        verb = "apply" if len(wrong) > 1 else "applies"
        raise ConditionError(
            f"{flags} {verb} to {'poses' if base.space == 'joint' else 'joints'}, but --condition "
            f"{name} streams {base.space}s; drop {flags} or choose {other}"
        )
    cond = dataclasses.replace(base, **given)
    _check(cond)
    return cond


def _check(c: Condition) -> None:
    for key in ("noise_mrad", "noise_mm", "noise_deg", "read_s", "delay_s", "retransmit_s"):
        value = getattr(c, key)
        if not (math.isfinite(value) and value >= 0):
            raise ConditionError(f"--{key.replace('_', '-')} must be a number >= 0, got {value!r}")
    if c.stamps not in ("sender", "arrival", "device"):
        raise ConditionError(f"--stamps {c.stamps!r}: choose sender, arrival or device")
    if c.reader not in ("newest", "every"):
        raise ConditionError(f"reader {c.reader!r}: choose newest or every")
    if c.reader == "every" and c.stamps == "arrival":
        raise ConditionError(
            "reader 'every' with arrival stamps gives messages released together one stamp; "
            "use reader 'newest' or stamps 'device'"
        )
    if c.transport not in ("tcp", "udp"):
        raise ConditionError(f"transport {c.transport!r}: choose tcp or udp")
    if not 0.0 <= c.loss < 1.0 or not c.loss_burst >= 1.0:
        raise ConditionError(
            f"--loss {c.loss:g}:{c.loss_burst:g}: give RATE in [0, 1) and a mean burst >= 1 message, e.g. --loss 0.01:4"
        )
    if c.loss and c.loss * (1.0 / c.loss_burst) / (1.0 - c.loss) > 1.0:
        raise ConditionError(
            f"--loss {c.loss:g}:{c.loss_burst:g} cannot be a Gilbert-Elliott chain; give longer bursts for this rate"
        )


def parse_loss(text: str) -> tuple[float, float]:
    """``RATE`` or ``RATE:BURST`` (e.g. ``0.01:4``) → (stationary loss rate, mean burst length)."""
    rate_text, _, burst_text = text.partition(":")
    try:
        loss, burst = float(rate_text), float(burst_text) if burst_text else 1.0
    except ValueError:
        raise ConditionError(f"--loss {text!r}: give RATE or RATE:BURST, e.g. --loss 0.01:4") from None
    return loss, burst
