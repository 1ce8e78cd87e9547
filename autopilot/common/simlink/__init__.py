"""The simulator link: the messages between plant and flight controller, their MAVLink encoding, and (with the
Zenoh transport) their keys."""
