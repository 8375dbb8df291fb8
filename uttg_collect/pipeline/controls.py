"""Episode control from outside the loop: keys on a terminal, SIGINT/SIGTERM always.

Keys (only when stdin is a TTY, through LeRobot's terminal listener; otherwise the timers alone end
episodes and nothing ever waits for input): ``n``/Right = save and next, ``r``/Left = discard and re-record,
``q``/Esc = save and stop. The first SIGINT/SIGTERM discards the episode in progress and lets the recorder
finalize the dataset. Further signals within :data:`REPEAT_WINDOW_S` of the first are the same request (``uv run``
in a non-TTY forwards the terminal's SIGINT, so the child sees two); a SIGINT after that aborts at once by raising
``KeyboardInterrupt`` (the CLI still prints its summary; saved episodes stay intact either way).
"""

from __future__ import annotations

import logging
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

from uttg_collect.pipeline.episode_end import EpisodeEvents

logger = logging.getLogger(__name__)

#: signals this soon after the first are the same request [s]
REPEAT_WINDOW_S = 1.0

KEYS = {"n": "next", "right": "next", "r": "rerecord", "left": "rerecord", "q": "stop", "esc": "stop"}


def start_keyboard(events: EpisodeEvents) -> object | None:
    """A started key listener when stdin is a terminal, else None (never blocks)."""
    if not sys.stdin.isatty():
        return None
    try:
        from lerobot.utils.keyboard_input import TerminalKeyListener
    except ImportError:
        return None

    def dispatch(name: str) -> None:
        what = KEYS.get(name.lower())
        if what:
            logger.info(
                "key %r: %s",
                name,
                {"next": "save episode, next", "rerecord": "re-record episode", "stop": "save episode, stop"}[what],
            )
            events.request(what)

    listener = TerminalKeyListener(dispatch)
    listener.start()
    logger.info("keys: n = save & next episode, r = re-record, q = save & stop")
    return listener


@contextmanager
def handle_signals(events: EpisodeEvents) -> Iterator[None]:
    """SIGINT/SIGTERM -> ``events.interrupted`` (see module docstring); handlers restored on exit."""
    first: dict[str, float] = {}

    def handler(signum: int, frame: object) -> None:
        now = time.monotonic()
        if "t" in first:
            if now - first["t"] < REPEAT_WINDOW_S or signum != signal.SIGINT:
                return  # the same request again (or a SIGTERM while finalizing): nothing new to do
            raise KeyboardInterrupt
        first["t"] = now
        logger.warning(
            "%s: discarding the episode in progress and finalizing the dataset (Ctrl-C again, after "
            "a second, to abort)",
            signal.Signals(signum).name,
        )
        events.request("interrupt")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
