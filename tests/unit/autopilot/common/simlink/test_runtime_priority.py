"""The real-time loops' scheduler: SCHED_FIFO where the process may (PX4 posix's tasks), else the normal one."""

import os
import threading

from autopilot.common.simlink.runtime import RT_PRIORITY, realtime_priority


def test_realtime_priority_changes_only_the_calling_thread_and_says_whether_it_could():
    got: dict = {}

    def loop_thread():
        got["ok"] = realtime_priority()
        got["policy"] = os.sched_getscheduler(0)
        got["priority"] = os.sched_getparam(0).sched_priority

    before = os.sched_getscheduler(0)
    t = threading.Thread(target=loop_thread)  # not pytest's own thread
    t.start()
    t.join()
    assert os.sched_getscheduler(0) == before  # this thread is untouched
    if got["ok"]:
        assert got["policy"] == os.SCHED_FIFO and got["priority"] == RT_PRIORITY
    else:  # no privilege: the normal scheduler, as PX4 falls back
        assert got["policy"] == before
