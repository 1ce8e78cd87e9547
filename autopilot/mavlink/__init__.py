"""The MAVLink vehicle interface: one module per microservice (telemetry streams, commands, …).

MAVLink 2 only: the environment flag must be set before pymavlink is first imported.
"""

import os

os.environ.setdefault("MAVLINK20", "1")
