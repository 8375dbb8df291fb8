"""Real-time scheduling of the wall clock's servo thread and planner process, where the OS allows it.

Why: on a shared machine the servo thread wakes every tick into a run queue that other processes fill; under
the normal time-sharing policy its wake-up then waits for their time slices (measured on the 2-core VM at
load ~3: p99 send lateness 4 ms at 210 Hz). A real-time policy (``SCHED_FIFO``) runs it as soon as it wakes,
which is what robot servo loops on Linux do (ros2_control, libfranka). It needs ``CAP_SYS_NICE`` or an
``rtprio`` limit (``/etc/security/limits.conf``); without them the servo runs at normal priority and says so
once. The thread sleeps until each tick and spins only its last fraction of a millisecond, so it cannot
starve the machine.
"""

from __future__ import annotations

import logging
import os
import threading

logger = logging.getLogger(__name__)

#: SCHED_FIFO priority of the servo thread (1..99; ros2_control's default is 50)
SERVO_PRIORITY = 50
#: and of the planner process's main thread, below the servo: it computes each tick 20 ms ahead, and under
#: the normal policy it fell behind on 3-35 % of the ticks on the busy 2-core VM
PLANNER_PRIORITY = 40


def make_current_thread_realtime(priority: int = SERVO_PRIORITY, tid: int | None = None) -> bool:
    """``SCHED_FIFO`` at ``priority`` for the calling thread (or thread/process ``tid``); False (logged) when
    the OS refuses."""
    policy = getattr(os, "SCHED_FIFO", None)
    if policy is None:
        logger.info("uttg: no real-time scheduling on this OS; the servo runs at normal priority")
        return False
    try:
        os.sched_setscheduler(threading.get_native_id() if tid is None else tid, policy, os.sched_param(priority))
    except OSError as err:
        logger.info(
            "uttg: real-time priority refused (%s); the servo runs at normal priority. Grant it with "
            "an rtprio limit (limits.conf) or CAP_SYS_NICE for steadier ticks on a busy machine",
            err,
        )
        return False
    logger.info(
        "uttg: %s at real-time priority (SCHED_FIFO %d)",
        "servo thread" if tid is None else f"planner process {tid}",
        priority,
    )
    return True


def make_servo_realtime(planner_pid: int | None) -> bool:
    """The calling (servo) thread at :data:`SERVO_PRIORITY` and, if that was allowed, the planner process
    ``planner_pid`` at :data:`PLANNER_PRIORITY`; False when the OS refused."""
    if not make_current_thread_realtime():
        return False
    if planner_pid is not None:
        make_current_thread_realtime(PLANNER_PRIORITY, planner_pid)
    return True
