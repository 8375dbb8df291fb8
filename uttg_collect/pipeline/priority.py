"""Real-time scheduling of the wall clock's servo thread, where the operating system allows it.

Why: on a shared machine the servo thread wakes every tick into a run queue that other processes fill; under
the normal time-sharing policy its wake-up then waits for their time slices (measured on the 2-core VM at
load ~3: p99 send lateness 4 ms at 210 Hz). A real-time policy (``SCHED_FIFO``) runs it as soon as it wakes,
which is what robot servo loops on Linux do (ros2_control, libfranka). It needs ``CAP_SYS_NICE`` or an
``rtprio`` limit (``/etc/security/limits.conf``); without them the servo runs at normal priority and says so
when it starts. The thread sleeps until each tick and spins only its last fraction of a millisecond, so it cannot
starve the machine.

Only the servo thread: a real-time planner process, which plans in bursts of milliseconds, preempts the
normal-priority threads that hold the servo's GIL and delays the servo instead (measured, 20 s at 200 Hz,
two interleaved rounds: ``uttg-record`` p99 0.36–0.45 ms with the servo alone real-time, 0.44–1.55 ms and a
58 ms stall with the planner real-time too, 0.73–0.87 ms with neither, the first 12 s of each run real-time;
with every episode's servo real-time, 0.21–0.29 ms: docs/recording.md).
"""

from __future__ import annotations

import logging
import os
import threading

logger = logging.getLogger(__name__)

#: SCHED_FIFO priority of the servo thread (1..99; ros2_control's default is 50)
SERVO_PRIORITY = 50


def make_servo_realtime() -> bool:
    """``SCHED_FIFO`` at :data:`SERVO_PRIORITY` for the calling (servo) thread; False (logged) when the OS
    refuses."""
    policy = getattr(os, "SCHED_FIFO", None)
    if policy is None:
        logger.info("uttg: no real-time scheduling on this OS; the servo runs at normal priority")
        return False
    try:
        os.sched_setscheduler(threading.get_native_id(), policy, os.sched_param(SERVO_PRIORITY))
    except OSError as err:
        logger.info(
            "uttg: real-time priority refused (%s); the servo runs at normal priority. Grant it with "
            "an rtprio limit (limits.conf) or CAP_SYS_NICE for steadier ticks on a busy machine",
            err,
        )
        return False
    logger.info("uttg: servo thread at real-time priority (SCHED_FIFO %d)", SERVO_PRIORITY)
    return True
