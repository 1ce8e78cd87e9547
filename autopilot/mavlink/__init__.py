"""The MAVLink vehicle interface: one module per microservice (telemetry streams, commands, …).

MAVLink 2 only: pymavlink comes from autopilot/common/mavlink_dialect.py, which sets it before pymavlink loads.
"""
