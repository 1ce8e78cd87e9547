"""Exit status of ``python -m autopilot``, ``python -m sim`` (and its ``run``, ``sitl``, ``compare``, ``router``)
and ``python -m gcs``.

One enum for the three CLIs. Each keeps its documented values (README.md, docs/fleet.md, docs/architecture.md),
and some of those give one number a different meaning in different commands, so a value can have one name per
meaning (an alias of the same member): 1 is NO_VEHICLE for ``gcs``, MISSION_NOT_COMPLETED for ``sim`` and
``sim run``, PROCESS_EXITED for ``sim sitl``, FLIGHT_RAISED for ``sim compare``. A stop by signal N is 128 + N
(autopilot/common/simlink/runtime.py).
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0
    NO_VEHICLE = 1  # gcs: no heartbeat (or the SITL stack did not start)
    MISSION_NOT_COMPLETED = 1  # sim, sim run: a waypoint not reached or a rotor command not valid
    PROCESS_EXITED = 1  # sim sitl: a simulator or autopilot exited by itself
    FLIGHT_RAISED = 1  # sim compare: a flight raised (recorded with its traceback; the others go on)
    USAGE = 2  # every CLI: bad arguments, scenario or file
    REFUSED = 3  # gcs: the vehicle refused (its MAV_RESULT or MAV_MISSION_RESULT is printed)
    PEER_LOST = 3  # sim: the autopilot lost or never seen; autopilot (--exit-on-sim-loss): the simulator lost
    NOT_HEALTHY = 3  # sim sitl: the fleet did not start or become healthy in time
    CLUSTER_LOST = 3  # sim compare: the scheduler or the local workers lost (the journal keeps what arrived)
    FLIGHT_FAILED = 4  # gcs: mission not completed, vehicle lost, or it left the commanded mode
    KILLED = 4  # sim sitl: stopped, but a process had to be killed
    INTERRUPTED = 130  # gcs, sim compare: Ctrl-C (128 + SIGINT)
