"""Episode starts in ``lerobot-record``, seen through its spoken announcements.

Why: lerobot-record gives a robot no reset hook; between episodes it only runs a reset phase with the same
calls. Its one episode-start signal is ``log_say("Recording episode N")``, which logs that text at INFO
before the episode's first frame (also with ``--play_sounds=false``). A sim robot that listens for it can
start every episode from a fresh scene (seed + N), so a multi-episode scripted recording is made of
independent episodes. The listener is installed on connect and removed on disconnect
(``--robot.reset_per_episode=false`` turns it off); it needs the root logger at INFO, as lerobot sets it.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable

_ANNOUNCEMENT = re.compile(r"Recording episode (\d+)")


class EpisodeAnnouncements(logging.Handler):
    """Calls ``on_episode(N)`` for each ``log_say("Recording episode N")`` record."""

    def __init__(self, on_episode: Callable[[int], None]) -> None:
        super().__init__(level=logging.INFO)
        self._on_episode = on_episode

    def emit(self, record: logging.LogRecord) -> None:
        if record.funcName != "log_say":
            return
        match = _ANNOUNCEMENT.fullmatch(str(record.msg))
        if match:
            self._on_episode(int(match.group(1)))

    def install(self) -> None:
        logging.getLogger().addHandler(self)

    def remove(self) -> None:
        logging.getLogger().removeHandler(self)
