"""MAVLink 2 and the dialects the project speaks, set once: every module takes pymavlink from here.

pymavlink's ``mavutil`` picks MAVLink 1 or 2 from the ``MAVLINK20`` environment variable when it is first imported,
so the variable is set here, before the import, and nothing else imports pymavlink's dialects or ``mavutil``
directly: whichever module loads first, the links are MAVLink 2. ``common`` is the standard dialect the services,
codecs and clients use; ``development`` carries the standard messages ``common`` lacks at pymavlink 2.4.50
(AVAILABLE_MODES, CURRENT_MODE, AVAILABLE_MODES_MONITOR: autopilot/mavlink/dialect.py sends them); ``mavftp``
is pymavlink's MAVLink FTP client, which the tests use as a third-party client.
"""

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavftp, mavutil, mavwp
from pymavlink.dialects.v20 import common, development

__all__ = ["common", "development", "mavftp", "mavutil", "mavwp"]
