"""Episode control from outside the loop: keys on a terminal, SIGINT/SIGTERM always.

Keys (only when stdin is a TTY, through LeRobot's terminal listener; otherwise the timers alone end
episodes and nothing ever waits for input): ``n``/Right = save and next, ``r``/Left = discard and re-record,
``q``/Esc = save and stop. The first SIGINT/SIGTERM discards the episode in progress and lets the recorder
finalize the dataset; a second SIGINT aborts at once (the saved episodes stay intact either way).
"""

from __future__ import annotations

import logging
import signal
import sys
from contextlib import contextmanager
from collections.abc import Iterator

from uttg_collect.pipeline.episode_end import EpisodeEvents

logger = logging.getLogger(__name__)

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
            logger.info("key %r: %s", name, {"next": "save episode, next", "rerecord": "re-record episode",
                                             "stop": "save episode, stop"}[what])
            events.request(what)

    listener = TerminalKeyListener(dispatch)
    listener.start()
    logger.info("keys: n = save & next episode, r = re-record, q = save & stop")
    return listener


@contextmanager
def handle_signals(events: EpisodeEvents) -> Iterator[None]:
    """SIGINT/SIGTERM -> ``events.interrupted`` (see module docstring); handlers restored on exit."""
    count = {"n": 0}

    def handler(signum: int, frame: object) -> None:
        count["n"] += 1
        if count["n"] > 1 and signum == signal.SIGINT:
            raise KeyboardInterrupt
        logger.warning("%s: discarding the episode in progress and finalizing the dataset (Ctrl-C again to abort)",
                       signal.Signals(signum).name)
        events.request("interrupt")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
