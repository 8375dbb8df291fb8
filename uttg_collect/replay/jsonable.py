"""Strict JSON of report dictionaries: numpy scalars and arrays as plain values, NaN/inf as null."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def _default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def dumps(data: Any) -> str:
    """``data`` as indented, strictly valid JSON."""
    return json.dumps(_clean(json.loads(json.dumps(data, default=_default))), indent=2, allow_nan=False)
