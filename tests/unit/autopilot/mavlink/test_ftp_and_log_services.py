"""The MAVLink FTP and log-download services without sockets: PX4's answers and error codes, paths that leave the
root refused before anything is touched, param.pck in both directions, LOG_* as PX4's log handler."""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import pytest

from autopilot.common import param_pack
from autopilot.common.mavftp import DATA_MAX, Err, Op, Payload, request
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mavlink.ftp_service import STALE, FtpService
from autopilot.mavlink.log_service import LogFolder, LogService
from autopilot.mavlink.param_pck import StoreParamFiles
from autopilot.params import ParamStore
from tests.support.mavlink_fakes import Client, Rig


class Ftp:
    def __init__(self, root: Path) -> None:
        self.rig = Rig()
        self.fc = FlightController(FlightControllerConfig(), [])
        self.store = ParamStore(self.fc)
        self.defaults = [self.store.value(i) for i in range(len(self.store))]
        self.service = FtpService(root, self.rig.port, StoreParamFiles(self.store, self.defaults))
        self.client = Client()
        self.seq = 0

    def ask(self, op: Op, data: bytes = b"", session: int = 0, offset: int = 0, size: int | None = None) -> Payload:
        self.seq += 2
        msg = self.client.msg(
            "file_transfer_protocol", 0, 1, 1, request(self.seq, op, session, offset, data, size).pack()
        )
        self.service.handle(self.rig.link, msg)
        (reply,) = self.rig.link.sent("FILE_TRANSFER_PROTOCOL")
        assert (reply.target_system, reply.target_component) == (255, 190)
        p = Payload.unpack(reply.payload)
        assert p.seq == self.seq + 1 and p.req_opcode == op
        return p

    def nak(self, op: Op, data: bytes = b"", **kw) -> int:
        p = self.ask(op, data, **kw)
        assert p.opcode == Op.NAK, p
        return p.data[0]

    def get(self, path: str) -> bytes:
        p = self.ask(Op.OPEN_FILE_RO, path.encode())
        assert p.opcode == Op.ACK, p
        size = int.from_bytes(p.data[:4], "little")
        out = b""
        while True:
            r = self.ask(Op.READ_FILE, offset=len(out))
            if r.opcode == Op.NAK:
                assert r.data[0] == Err.EOF
                break
            out += r.data
        assert self.ask(Op.TERMINATE_SESSION).opcode == Op.ACK
        assert len(out) == size
        return out

    def put(self, path: str, data: bytes) -> None:
        assert self.ask(Op.CREATE_FILE, path.encode()).opcode == Op.ACK
        for ofs in range(0, len(data), DATA_MAX):
            assert self.ask(Op.WRITE_FILE, data[ofs : ofs + DATA_MAX], offset=ofs).opcode == Op.ACK
        assert self.ask(Op.TERMINATE_SESSION).opcode == Op.ACK


@pytest.fixture
def ftp(tmp_path: Path) -> Ftp:
    root = tmp_path / "root"
    (root / "log" / "sess001").mkdir(parents=True)
    (root / "data").mkdir()
    (root / "log" / "sess001" / "log001.ulg").write_bytes(bytes(range(256)) * 3)
    (tmp_path / "secret").write_text("never served")
    return Ftp(root)


def test_list_gives_px4_entries_and_eof_past_the_end(ftp: Ftp) -> None:
    p = ftp.ask(Op.LIST_DIRECTORY, b"/")
    assert p.opcode == Op.ACK and p.data.split(b"\0")[:-1] == [b"Ddata", b"Dlog"]
    p = ftp.ask(Op.LIST_DIRECTORY, b"/log/sess001")
    assert p.data == b"Flog001.ulg\t768\0"
    assert ftp.nak(Op.LIST_DIRECTORY, b"/log/sess001", offset=1) == Err.EOF


def test_read_write_crc_rename_remove_and_truncate(ftp: Ftp, tmp_path: Path) -> None:
    assert ftp.get("/log/sess001/log001.ulg") == bytes(range(256)) * 3
    data = os.urandom(1000)
    ftp.put("/data/blob.bin", data)
    root = tmp_path / "root"
    assert (root / "data" / "blob.bin").read_bytes() == data
    assert ftp.nak(Op.CREATE_FILE, b"/data/blob.bin") == Err.FILE_EXISTS  # PX4: O_CREAT | O_EXCL
    crc = ftp.ask(Op.CALC_FILE_CRC32, b"/data/blob.bin")
    assert int.from_bytes(crc.data, "little") == zlib.crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF  # PX4's crc32part
    assert ftp.ask(Op.TRUNCATE_FILE, b"/data/blob.bin", offset=10).opcode == Op.ACK
    assert (root / "data" / "blob.bin").read_bytes() == data[:10]
    assert ftp.ask(Op.RENAME, b"/data/blob.bin\0/data/b2.bin").opcode == Op.ACK
    assert ftp.ask(Op.CREATE_DIRECTORY, b"/data/sub").opcode == Op.ACK
    assert ftp.nak(Op.CREATE_DIRECTORY, b"/data/sub") == Err.FILE_EXISTS
    assert ftp.ask(Op.REMOVE_DIRECTORY, b"/data/sub").opcode == Op.ACK
    assert ftp.ask(Op.REMOVE_FILE, b"/data/b2.bin").opcode == Op.ACK
    assert ftp.nak(Op.REMOVE_FILE, b"/data/b2.bin") == Err.FILE_NOT_FOUND
    assert ftp.nak(Op.OPEN_FILE_RO, b"/data/none") == Err.FILE_NOT_FOUND
    assert not list((root / "data").iterdir())


def test_sessions_as_px4(ftp: Ftp) -> None:
    assert ftp.nak(Op.READ_FILE) == Err.INVALID_SESSION
    assert ftp.ask(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg").opcode == Op.ACK
    assert ftp.nak(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg") == Err.NO_SESSIONS_AVAILABLE
    assert ftp.nak(Op.READ_FILE, session=3) == Err.INVALID_SESSION
    assert ftp.nak(Op.READ_FILE, offset=768) == Err.EOF
    assert ftp.ask(Op.RESET_SESSIONS).opcode == Op.ACK
    assert ftp.nak(Op.TERMINATE_SESSION) == Err.INVALID_SESSION
    # a session its client forgot gives way to a new open after STALE s without a request
    assert ftp.ask(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg").opcode == Op.ACK
    ftp.rig.clock += STALE - 0.1
    assert ftp.nak(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg") == Err.NO_SESSIONS_AVAILABLE
    ftp.rig.clock += 0.2
    assert ftp.ask(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg", session=7).session == 7
    assert ftp.ask(Op.READ_FILE, session=7).size == DATA_MAX
    assert ftp.ask(Op.TERMINATE_SESSION, session=7).opcode == Op.ACK
    assert ftp.nak(Op(Op.BURST_READ_FILE), size=240) == Err.INVALID_DATA_SIZE
    msg = ftp.client.msg("file_transfer_protocol", 0, 1, 1, Payload(1, 0, 77, 0, 0, 0, 0, b"").pack())
    ftp.service.handle(ftp.rig.link, msg)
    (reply,) = ftp.rig.link.sent("FILE_TRANSFER_PROTOCOL")
    assert Payload.unpack(reply.payload).data[0] == Err.UNKNOWN_COMMAND


def test_burst_read_streams_the_file_from_poll(ftp: Ftp) -> None:
    assert ftp.ask(Op.OPEN_FILE_RO, b"/log/sess001/log001.ulg").opcode == Op.ACK
    ftp.seq += 2
    msg = ftp.client.msg("file_transfer_protocol", 0, 1, 1, request(ftp.seq, Op.BURST_READ_FILE, size=80).pack())
    ftp.service.handle(ftp.rig.link, msg)
    assert ftp.rig.link.sent("FILE_TRANSFER_PROTOCOL") == []  # no ACK of its own: the data is the answer
    ftp.service.poll(0.0)
    parts = [Payload.unpack(r.payload) for r in ftp.rig.link.sent("FILE_TRANSFER_PROTOCOL")]
    assert b"".join(p.data for p in parts) == bytes(range(256)) * 3
    assert [p.seq for p in parts] == [ftp.seq + 1 + k for k in range(len(parts))]
    assert [p.burst_complete for p in parts] == [0] * (len(parts) - 1) + [1]
    ftp.seq += 2
    msg = ftp.client.msg("file_transfer_protocol", 0, 1, 1, request(ftp.seq, Op.BURST_READ_FILE, offset=768).pack())
    ftp.service.handle(ftp.rig.link, msg)
    ftp.service.poll(0.0)
    (eof,) = [Payload.unpack(r.payload) for r in ftp.rig.link.sent("FILE_TRANSFER_PROTOCOL")]
    assert (eof.opcode, eof.data[0], eof.burst_complete) == (Op.NAK, Err.EOF, 1)


@pytest.mark.parametrize("path", ["/..", "../secret", "/log/../../secret", "//../secret", "/data/../../secret"])
def test_paths_that_leave_the_root_are_refused(ftp: Ftp, tmp_path: Path, path: str) -> None:
    for op in (
        Op.LIST_DIRECTORY,
        Op.OPEN_FILE_RO,
        Op.REMOVE_FILE,
        Op.CALC_FILE_CRC32,
        Op.CREATE_FILE,
        Op.TRUNCATE_FILE,
        Op.CREATE_DIRECTORY,
    ):
        assert ftp.nak(op, path.encode()) == Err.FILE_PROTECTED
    assert ftp.nak(Op.RENAME, b"/data\0" + path.encode()) == Err.FILE_PROTECTED
    assert (tmp_path / "secret").read_text() == "never served"


def test_a_symlink_out_of_the_root_is_refused_and_listed_as_skip(ftp: Ftp, tmp_path: Path) -> None:
    link = tmp_path / "root" / "data" / "out"
    link.symlink_to(tmp_path / "secret")
    assert ftp.nak(Op.OPEN_FILE_RO, b"/data/out") == Err.FILE_PROTECTED
    assert ftp.nak(Op.WRITE_FILE) == Err.INVALID_SESSION
    assert ftp.nak(Op.OPEN_FILE_WO, b"/data/out") == Err.FILE_PROTECTED
    assert ftp.ask(Op.LIST_DIRECTORY, b"/data").data == b"S\0"
    assert ftp.nak(Op.REMOVE_FILE, b"/") == Err.FILE_PROTECTED  # nor the root itself


def test_param_pck_holds_the_table_and_an_upload_sets_it(ftp: Ftp) -> None:
    rows = param_pack.decode(ftp.get("@PARAM/param.pck"))
    assert [r.name for r in rows] == [p.name for p in ftp.store.params]
    assert [r.value for r in rows] == pytest.approx([ftp.store.value(i) for i in range(len(ftp.store))], rel=1e-6)
    i = ftp.store.index["MPC_LAND_SPEED"]
    ftp.store.set("MPC_LAND_SPEED", 1.5)
    with_defaults = param_pack.decode(ftp.get("/@PARAM/param.pck?withdefaults=1"))
    assert with_defaults[i].default == pytest.approx(ftp.defaults[i]) and with_defaults[i].value == 1.5
    assert all(r.default is None for k, r in enumerate(with_defaults) if k != i)
    upload = param_pack.encode(
        [
            param_pack.Packed("MPC_LAND_SPEED", param_pack.FLOAT, 0.8),
            param_pack.Packed("SDLOG_MODE", param_pack.INT8, 2),
            param_pack.Packed("NO_SUCH_PARAM", param_pack.FLOAT, 1.0),
            param_pack.Packed("MPC_XY_VEL_MAX", param_pack.FLOAT, 1e9),
        ]
    )
    before = ftp.store.revision
    ftp.put("@PARAM/param.pck", upload)
    assert ftp.store.value(i) == pytest.approx(0.8)
    assert ftp.fc.config.logger.mode == 2
    assert ftp.store.revision == before + 2  # the two it could set
    assert ftp.rig.said("unknown parameter NO_SUCH_PARAM") and ftp.rig.said("MPC_XY_VEL_MAX")
    ftp.put("@PARAM/param.pck", b"\x1b\x67\x05\x00")
    assert ftp.rig.said("shorter than the 6-byte header")
    assert ftp.nak(Op.OPEN_FILE_RO, b"@PARAM/other") == Err.FILE_NOT_FOUND
    assert ftp.nak(Op.REMOVE_FILE, b"@PARAM/param.pck") == Err.FILE_PROTECTED


def test_param_pack_errors_name_the_offset() -> None:
    good = param_pack.encode([param_pack.Packed("ABC", param_pack.FLOAT, 1.0)])
    with pytest.raises(param_pack.PackError, match="magic"):
        param_pack.decode(b"\0\0" + good[2:])
    with pytest.raises(param_pack.PackError, match="offset 6: truncated"):
        param_pack.decode(good[:-1])
    with pytest.raises(param_pack.PackError, match="header says 2"):
        param_pack.decode(good[:2] + b"\2\0" + good[4:])


# --- log download --------------------------------------------------------------------------------------------


def _logs(tmp_path: Path) -> tuple[Rig, LogService, list[Path]]:
    root = tmp_path / "log"
    files = []
    for k, size in enumerate((1000, 900, 0)):
        p = root / f"sess00{k + 1}" / "log001.ulg"
        p.parent.mkdir(parents=True)
        p.write_bytes(os.urandom(size))
        files.append(p)
    rig = Rig()
    return rig, LogService(LogFolder(root, writing=lambda: files[2]), rig.port), files


def test_log_list_and_download_as_px4(tmp_path: Path) -> None:
    rig, svc, files = _logs(tmp_path)
    c = Client()
    svc._list(rig.link, c.msg("log_request_list", 1, 1, 0, 0xFFFF))
    svc.poll(0.0)
    entries = rig.link.sent("LOG_ENTRY")
    assert [(e.id, e.num_logs, e.last_log_num, e.size) for e in entries] == [
        (0, 3, 2, 1000),
        (1, 3, 2, 900),
        (2, 3, 2, 0),
    ]
    svc._data(rig.link, c.msg("log_request_data", 1, 1, 1, 0, 0xFFFFFFFF))
    got = b""
    for _ in range(5):
        svc.poll(0.0)
        for d in rig.link.sent("LOG_DATA"):
            assert d.id == 1 and d.ofs == len(got)
            got += bytes(d.data[: d.count])
    assert got == files[1].read_bytes()  # 900 = 10 × 90: no short last packet, and no more after it
    svc._data(rig.link, c.msg("log_request_data", 1, 1, 0, 950, 500))
    svc.poll(0.0)
    part = rig.link.sent("LOG_DATA")
    assert [(d.ofs, d.count) for d in part] == [(950, 50)]
    svc._data(rig.link, c.msg("log_request_data", 1, 1, 0, 5000, 90))  # beyond the end: one empty LOG_DATA
    svc.poll(0.0)
    assert [(d.ofs, d.count) for d in rig.link.sent("LOG_DATA")] == [(5000, 0)]
    svc._erase(rig.link, c.msg("log_erase", 1, 1))
    assert [p.exists() for p in files] == [False, False, True]  # the log being written stays


def test_no_logs_is_one_entry_with_num_logs_0(tmp_path: Path) -> None:
    rig = Rig()
    svc = LogService(LogFolder(tmp_path / "log"), rig.port)
    svc._list(rig.link, Client().msg("log_request_list", 1, 1, 0, 0xFFFF))
    svc.poll(0.0)
    assert [(e.id, e.num_logs, e.size) for e in rig.link.sent("LOG_ENTRY")] == [(0, 0, 0)]


@pytest.mark.parametrize("ftp", [False, True])
def test_autopilot_version_claims_ftp_only_when_it_is_served(ftp: bool) -> None:
    from autopilot.common.mavlink_dialect import common as m
    from autopilot.mavlink import identity
    from tests.support.mavlink_fakes import FakeSender

    link = FakeSender()
    identity.send_autopilot_version(link.mav, 1, ftp)
    (v,) = link.sent("AUTOPILOT_VERSION")
    assert bool(v.capabilities & m.MAV_PROTOCOL_CAPABILITY_FTP) == ftp
