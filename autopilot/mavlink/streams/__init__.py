"""Telemetry streams, one small module each (PX4's ``src/modules/mavlink/streams/`` layout).

A stream (stream.py) names its message id, its default rate on the ground-station link and on the API link (PX4's
NORMAL and ONBOARD defaults, docs/px4-compatibility.md §1.2), and one ``send(mav, telemetry)`` function; registry.py
lists them all. SET_MESSAGE_INTERVAL only edits a link's table of intervals; REQUEST_MESSAGE calls ``send`` once.
"""
