"""The per-episode metadata dictionary (layout documented in :mod:`uttg_collect.dataset.episode_store`)."""

from __future__ import annotations

from typing import Any

from uttg_collect.pipeline.episode import EpisodeResult
from uttg_collect.pipeline.episode_metrics import command_metrics, ik_metrics, input_metrics, timing_metrics
from uttg_collect.pipeline.rig import Rig

#: what the servo counted: ticks the planner had not computed in time, how many of those were sent from the
#: published plan, and ticks on which the output guard changed the command (all 0 in a healthy episode)
SERVO_KEYS = ("command_underruns", "underrun_plan_ticks", "guard_acted")


def servo_counters(result: EpisodeResult) -> dict[str, int]:
    return {key: int(result.counters.get(key, 0)) for key in SERVO_KEYS}


def episode_meta(rig: Rig, result: EpisodeResult, task: str, labels: dict[str, Any]) -> dict[str, Any]:
    """JSON-able metadata of a finished episode (the keys of :class:`EpisodeMeta`, which the writer stores);
    ``labels`` adds mode/predict as the user chose them."""
    described = rig.describe()
    inputs = input_metrics(result.log)
    rates = dict(described["rates"])
    rates["input_measured_hz"] = inputs.get("measured_rate_hz")
    return {
        "task": task,
        "robot": described["robot"],
        "env": described["env"],
        "mode": labels.get("mode"),
        "predict": labels.get("predict"),
        "method": described["method"],
        "clock": result.clock,
        "rates": rates,
        "limits": described["limits"],
        "gripper_margin": rig.config.gripper_margin,
        "actuator_groups": described["actuator_groups"],
        "software": described["software"],
        "cameras": described["cameras"],
        "image_size": described["image_size"],
        "scene": result.scene,
        "source": {**rig.source.describe(), **labels.get("source", {})},
        "outcome": {
            "success": bool(result.success),
            "max_reward": float(result.max_reward),
            "reason": result.reason,
            "frames": int(result.frames),
            "duration_s": float(result.frames / rig.config.fps),
            "sim_s": float(result.sim_s),
        },
        "metrics": command_metrics(result.log, rig.limits, rig.config.generator.rate_out, rig.robot.arm_indices),
        "follower": result.follower_stats,
        "ik": {**ik_metrics(result.log), "rejected_inputs": result.counters.get("input_rejected", 0)},
        "inputs": {
            **inputs,
            "watchdog_stalls": result.counters.get("watchdog_stalls", 0),
            "source_stats": result.source_stats,
        },
        "sim": {"clipped_commands": result.counters.get("clipped_commands", 0)},
        "servo": servo_counters(result),
        "timing": timing_metrics(result.log, result.wall_s, result.sim_s),
    }
