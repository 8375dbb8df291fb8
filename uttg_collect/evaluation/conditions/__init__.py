"""Input conditions of the stream benchmark: what a real device and network do to the operator's motion."""

from uttg_collect.evaluation.conditions.presets import (
    PRESETS,
    Condition,
    ConditionError,
    parse_loss,
    resolve_condition,
)

__all__ = ["PRESETS", "Condition", "ConditionError", "parse_loss", "resolve_condition"]
