"""A MAVLink client on one of a vehicle's loopback links (udpin, as QGC and MAVSDK listen), for in-process interface
tests: what it received from others, apart from the vehicle's own traffic."""

from autopilot.common.mavlink_dialect import mavutil
from autopilot.mavlink.link import frame_source
from tests.support.procs import udp_port

m = mavutil.mavlink


class Peer:
    """A client on one of the vehicle's links (udpin, as QGC and MAVSDK listen): what it received from others."""

    def __init__(self, sysid: int, compid: int = 190, key: bytes | None = None) -> None:
        self.port = udp_port()
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{self.port}", source_system=sysid, source_component=compid
        )
        if key is not None:
            # signs what it sends; as an observer it takes everything in (and reports get_signed() as checked)
            self.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=lambda _mav, _msg_id: True)
        self.got: list = []
        self.from_vehicle: list = []

    def read(self) -> None:
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            if msg.get_type() == "BAD_DATA":
                continue
            mine = frame_source(bytes(msg.get_msgbuf()))[0] == 1
            (self.from_vehicle if mine else self.got).append(msg)  # the vehicle's own traffic apart

    def received(self, kind: str) -> list:
        return [x for x in self.got if x.get_type() == kind]

    def send_as(self, sysid: int, name: str, *args, signed: bool | None = None, compid: int | None = None) -> bytes:
        """Send a message with this source sysid (and compid, signing on or off); return its frame."""
        mav = self.conn.mav
        old_sys, old_sign, old_comp = mav.srcSystem, mav.signing.sign_outgoing, mav.srcComponent
        mav.srcSystem = sysid
        mav.srcComponent = old_comp if compid is None else compid
        if signed is not None:
            mav.signing.sign_outgoing = signed and mav.signing.secret_key is not None
        try:
            msg = getattr(mav, f"{name}_encode")(*args)
            buf = bytes(msg.pack(mav))
        finally:
            mav.srcSystem, mav.signing.sign_outgoing, mav.srcComponent = old_sys, old_sign, old_comp
        self.conn.write(buf)
        return buf
