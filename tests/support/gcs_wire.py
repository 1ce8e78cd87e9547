"""A byte wire between a vehicle's MAVLink encoder and a ground station's decoder, and the messages and rendering
helpers the dashboard tests feed through it."""

from rich.console import Console

from autopilot.common.modes import Mode
from gcs.link import m


class Wire:
    """One MAVLink encoder (the vehicle, with its own sequence numbers) and one decoder (the ground station)."""

    def __init__(self, sysid=1, compid=1):
        self.out = bytearray()
        self.tx = m.MAVLink(self, srcSystem=sysid, srcComponent=compid)
        self.rx = m.MAVLink(None)

    def write(self, data):
        self.out += data

    def send(self, msg, deliver=True):
        """Encode ``msg`` (advancing the sequence number); decoded, or None when ``deliver`` is False (lost)."""
        self.tx.send(msg)
        data, self.out = bytes(self.out), bytearray()
        if not deliver:
            return None
        msgs = self.rx.parse_buffer(data)
        assert msgs is not None and len(msgs) == 1
        return msgs[0]


def text(dash, now, width=120):
    console = Console(record=True, width=width, force_terminal=False)
    console.print(dash.render(now))
    return console.export_text()


def heartbeat(mode=Mode.MISSION, armed=True, state=m.MAV_STATE_ACTIVE, autopilot=m.MAV_AUTOPILOT_PX4, custom=None):
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return m.MAVLink_heartbeat_message(
        m.MAV_TYPE_QUADROTOR, autopilot, base, mode.custom_mode if custom is None else custom, state, 3
    )


def attitude(roll=0.0, pitch=0.0, yaw=0.0):
    return m.MAVLink_attitude_message(0, roll, pitch, yaw, 0.0, 0.0, 0.0)


def feed(dash, wire, msgs, now):
    for msg in msgs:
        dash.update(wire.send(msg), now)
