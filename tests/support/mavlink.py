"""MAVLink helpers shared by the tests and the benchmarks: a pymavlink client on a loopback UDP port, a fresh
simulator + autopilot to talk to, parameter set/read, and mission upload/download."""

import math
import socket
import struct
import time

from pymavlink.dialects.v20 import all as all_dialect

from autopilot.common.mavlink_dialect import common, mavutil
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

m = mavutil.mavlink
NAN = math.nan
_ALL = all_dialect.MAVLink(None)


def beyond_common(msg):
    """A message of a type pymavlink's common dialect lacks (e.g. the standard-modes messages), decoded: as it came
    when the client's dialect knows it (mavutil's default, ``all``), else (UNKNOWN_<id>, with MAVLINK_DIALECT=common)
    decoded with the ``all`` dialect; None for a common message or what ``all`` cannot read either."""
    if msg.get_type().startswith("UNKNOWN_"):
        decoded = _ALL.parse_buffer(bytes(msg.get_msgbuf())) or []
        return decoded[0] if decoded else None
    if msg.get_type() == "BAD_DATA" or msg.get_msgId() in common.mavlink_map:
        return None
    return msg


RECEIVE_BUFFER = 4 << 20  # bytes (the kernel caps it at net.core.rmem_max)


class Client:
    def __init__(self, port: int) -> None:
        self.port = port
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        # A test reads between waits: at speed 3 two vehicles stream ~600 datagrams a second to one port, which
        # overflow the kernel's default 208 kB receive buffer in a 0.3 s pause and drop whatever comes next (a
        # COMMAND_ACK included). A ground station reading continuously needs no more.
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
        self.texts: list[str] = []
        self.seen_beyond_common: set[str] = set()

    def recv(self, types, timeout=10.0, cond=lambda msg: True):
        return self._recv(types, timeout, cond, lambda msg: msg)

    def recv_beyond_common(self, types, timeout=10.0, cond=lambda msg: True):
        """Like recv, for messages beyond the common dialect (``beyond_common``); remembers every such type seen."""

        def extra(msg):
            found = beyond_common(msg)
            if found is not None:
                self.seen_beyond_common.add(found.get_type())
            return found

        return self._recv(types, timeout, cond, extra)

    def _recv(self, types, timeout, cond, view):
        """The first message, as ``view`` sees it (None: skip), of one of ``types`` that satisfies ``cond``;
        every STATUSTEXT on the way is kept in ``texts``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
            msg = view(msg)
            if msg is not None and msg.get_type() in types and cond(msg):
                return msg
        raise AssertionError(f"no {types} within {timeout} s")

    def command(self, cmd, *params, target_component=1):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, target_component, cmd, 0, *p)
        return self.recv(["COMMAND_ACK"], cond=lambda a: a.command == cmd).result

    def wait_text(self, text, timeout=30.0):
        if any(text in t for t in self.texts):
            return
        self.recv(["STATUSTEXT"], timeout, cond=lambda s: text in s.text)

    def drain(self):
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def close(self):
        self.conn.close()


def _start(procs, *ap_extra, name="autopilot"):
    zp, up = free_port(), udp_port()
    client = Client(up)
    procs.start(f"sim-{name}", sim_args(zp, "--speed", "3", "--duration", "120", "--no-figure"))
    procs.start(name, autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}", *ap_extra))
    client.recv(
        ["SYS_STATUS"], timeout=30, cond=lambda s: s.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
    )
    return client


def _name(v):
    return v.param_id if isinstance(v.param_id, str) else v.param_id.decode()


def _set(c, name, value, kind=m.MAV_PARAM_TYPE_REAL32):
    raw = struct.unpack("<f", struct.pack("<i", int(value)))[0] if kind == m.MAV_PARAM_TYPE_INT32 else value
    c.conn.mav.param_set_send(1, 1, name.encode(), raw, kind)
    v = c.recv(["PARAM_VALUE"], cond=lambda p: _name(p) == name)
    if v.param_type == m.MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", v.param_value))[0], v
    return v.param_value, v


HOME = (47.397742, 8.545594)


ITEM_FIELDS = "seq frame command current autocontinue param1 param2 param3 param4 x y z".split()


def item(seq, frame, command, p=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=0.0, current=0):
    """One mission item as upload() and download() take it: MISSION_ITEM_INT's fields by name."""
    return dict(zip(ITEM_FIELDS, (seq, frame, command, current, 1, *p, x, y, z)))


def _wp(seq, n, e, alt, frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd=m.MAV_CMD_NAV_WAYPOINT, p=(0.0, 0.5, 0.0, NAN)):
    lat = HOME[0] + n / 111194.9
    lon = HOME[1] + e / (111194.9 * math.cos(math.radians(HOME[0])))
    return item(seq, frame, cmd, p, round(lat * 1e7), round(lon * 1e7), alt, current=int(seq == 0))


def upload(c, items, use_float=False, mission_type=0):
    c.conn.mav.mission_count_send(1, 1, len(items), mission_type)
    sent = 0
    while True:
        msg = c.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout=5)
        if msg.get_type() == "MISSION_ACK":
            return msg.type, sent
        assert msg.get_type() == "MISSION_REQUEST_INT"  # the vehicle always asks with the INT form
        fields = [items[msg.seq][k] for k in ITEM_FIELDS]
        if use_float:
            scale = 1e-4 if fields[1] == m.MAV_FRAME_LOCAL_NED else 1e-7
            fields[9:11] = fields[9] * scale, fields[10] * scale
            c.conn.mav.mission_item_send(1, 1, *fields, mission_type)
        else:
            c.conn.mav.mission_item_int_send(1, 1, *fields, mission_type)
        sent += 1


def download(c, use_float=False, mission_type=0):
    c.conn.mav.mission_request_list_send(1, 1, mission_type)
    count = c.recv(["MISSION_COUNT"], cond=lambda x: x.mission_type == mission_type).count
    out = []
    for seq in range(count):
        if use_float:
            c.conn.mav.mission_request_send(1, 1, seq, mission_type)
            out.append(c.recv(["MISSION_ITEM"], cond=lambda x, s=seq: x.seq == s))
        else:
            c.conn.mav.mission_request_int_send(1, 1, seq, mission_type)
            out.append(c.recv(["MISSION_ITEM_INT"], cond=lambda x, s=seq: x.seq == s))
    c.conn.mav.mission_ack_send(1, 1, 0, mission_type)
    return out


def fence_vertex(seq, n, e, count, command=m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION):
    """A fence polygon vertex n, e metres from home (param1: the polygon's vertex count)."""
    return _wp(seq, n, e, 0.0, cmd=command, p=(float(count), 0.0, 0.0, 0.0)) | {"current": 0}


def fence_square(half, seq0=0, command=m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION):
    corners = ((half, half), (half, -half), (-half, -half), (-half, half))
    return [fence_vertex(seq0 + i, n, e, 4, command) for i, (n, e) in enumerate(corners)]


def rally_point(seq, n, e, alt=10.0):
    return _wp(seq, n, e, alt, cmd=m.MAV_CMD_NAV_RALLY_POINT, p=(0.0, 0.0, 0.0, 0.0)) | {"current": 0}


MISSION = [
    _wp(0, 0, 0, 2.0),
    _wp(1, 5, 0, 2.0),
    _wp(2, 5, 5, 3.0),
    item(3, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_CHANGE_SPEED, (1.0, 3.0, -1.0, 0.0), z=NAN),
    item(4, m.MAV_FRAME_MISSION, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, (NAN, NAN, NAN, NAN)),
]
