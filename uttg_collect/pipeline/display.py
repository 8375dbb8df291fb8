"""Optional live view of the recorded frames in the rerun viewer (``--display_data true``, ``viz`` extra)."""

from __future__ import annotations

import importlib.util
import logging
from typing import Any

from uttg_collect.pipeline.frames import Frame

logger = logging.getLogger(__name__)


class RerunDisplay:
    """Logs each frame's joints, command and images through LeRobot's rerun helpers."""

    def __init__(self, names: tuple[str, ...], session: str = "uttg_record") -> None:
        from lerobot.utils.visualization_utils import init_rerun

        self.names = names
        init_rerun(session_name=session)

    def add_frame(self, frame: Frame) -> None:
        from lerobot.utils.visualization_utils import log_rerun_data

        observation: dict[str, Any] = {f"{n}": float(v) for n, v in zip(self.names, frame.state, strict=True)}
        observation.update(frame.images)
        action = {f"{n}": float(v) for n, v in zip(self.names, frame.action, strict=True)}
        log_rerun_data(observation=observation, action=action)


def make_display(enabled: bool, names: tuple[str, ...]) -> RerunDisplay | None:
    """The viewer when asked for and installed; otherwise None (with a hint when it was asked for)."""
    if not enabled:
        return None
    if importlib.util.find_spec("rerun") is None:
        logger.warning(
            "--display_data needs rerun-sdk: install the viz extra (uv sync --extra viz); recording without the viewer"
        )
        return None
    return RerunDisplay(names)
