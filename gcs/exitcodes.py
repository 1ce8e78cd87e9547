"""Exit status of ``python -m gcs``, one definition for every command."""

OK = 0
NO_VEHICLE = 1  # no heartbeat (or the SITL stack did not start)
USAGE = 2  # bad arguments or file
REFUSED = 3  # the vehicle refused: the MAV_RESULT or MAV_MISSION_RESULT is printed
FLIGHT_FAILED = 4  # mission not completed, vehicle lost, or it left the commanded mode
INTERRUPTED = 130  # Ctrl-C
