"""Position mode flown with MANUAL_CONTROL sticks by real clients over real MAVLink (lockstep, simulated time):
pymavlink as a joystick ground station (QGC's virtual joystick sends the same), and MAVSDK's manual_control
plugin. Expected values come from PX4's stick formulas written out here (deadzone MPC_HOLD_DZ 0.1, expo 0.6)."""

import asyncio
import math
import time

import pytest

from tests.support.mavlink import _set, _start, m

POSCTL = 3 << 16
RTL = (4 << 16) | (5 << 24)
ALTCTL = 2 << 16
LOSS_T = 3.0  # s simulated: COM_RC_LOSS_T for these tests (PX4's 0.5 s is 0.17 s of wall time at speed 3)


def curve(x, e=0.6, dz=0.1):
    y = 0.0 if abs(x) <= dz else math.copysign((abs(x) - dz) / (1.0 - dz), x)
    return (1.0 - e) * y + e * y**3


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class Joystick:
    """Sends MANUAL_CONTROL every 50 ms wall while reading the vehicle's messages; keeps the newest of each."""

    def __init__(self, client, target=1):
        self.c = client
        self.target = target
        self.sticks = (0, 0, 500, 0)  # x, y, z, r as MAVLink carries them
        self.sending = True
        self.latest: dict = {}
        self._next = 0.0

    def run(self, seconds, until=None, sample=None):
        """Pump for ``seconds`` wall, or until ``until(self)`` holds (then True); ``sample(msg)`` sees each one."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if self.sending and time.monotonic() >= self._next:
                self.c.conn.mav.manual_control_send(self.target, *self.sticks, 0)
                self._next = time.monotonic() + 0.05
            msg = self.c.conn.recv_match(blocking=True, timeout=0.02)
            if msg is None:
                continue
            kind = msg.get_type()
            self.latest[kind] = msg
            if kind == "STATUSTEXT":
                self.c.texts.append(msg.text)
            if sample is not None:
                sample(msg)
            if until is not None and until(self):
                return True
        return False

    def said(self, fragment):
        return any(fragment in t for t in self.c.texts)

    @property
    def pos(self):
        return self.latest["LOCAL_POSITION_NED"]


def test_position_mode_with_pymavlink_sticks(procs):
    c = _start(procs)
    assert _set(c, "COM_RC_LOSS_T", LOSS_T)[0] == pytest.approx(LOSS_T)
    js = Joystick(c, target=2)  # sticks for another vehicle do not count
    js.run(0.5)
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 3, 0) == m.MAV_RESULT_DENIED
    c.wait_text("POSCTL refused: No manual control input")
    js.target = 1
    js.run(0.5)
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 3, 0) == m.MAV_RESULT_ACCEPTED
    assert js.run(5.0, until=lambda j: "HEARTBEAT" in j.latest and j.latest["HEARTBEAT"].custom_mode == POSCTL)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED

    # armed with the throttle centred: it idles on the ground; above 65 % it takes off
    js.run(1.5)
    assert js.pos.z > -0.05
    js.sticks = (0, 0, 900, 0)  # throttle 0.8
    climb = []
    assert js.run(
        20.0,
        until=lambda j: j.pos.z < -6.5,
        sample=lambda x: climb.append(x.vz) if x.get_type() == "LOCAL_POSITION_NED" and -6.0 < x.z < -4.5 else None,
    )
    assert sum(climb) / len(climb) == pytest.approx(-3.0 * curve(0.8), abs=0.1)  # MPC_Z_VEL_MAX_UP: 1.78 m/s

    # centred: the altitude locks and holds
    js.sticks = (0, 0, 500, 0)
    js.run(5.0)
    z1 = js.pos.z
    js.run(1.5)
    assert abs(js.pos.z - z1) < 0.1

    # yaw stick counter-clockwise at half deflection: MPC_MAN_Y_MAX x the curve, 34.6 deg/s
    js.sticks = (0, 0, 500, -500)
    js.run(0.5)
    rates = []
    js.run(0.7, sample=lambda x: rates.append(x.yawspeed) if x.get_type() == "ATTITUDE" else None)
    assert math.degrees(sum(rates) / len(rates)) == pytest.approx(-150.0 * curve(0.5), rel=0.08)
    assert js.run(20.0, until=lambda j: abs(j.latest["ATTITUDE"].yaw) < math.radians(12.0))  # turned to north
    js.sticks = (0, 0, 500, 0)
    js.run(1.5)
    heading = js.latest["ATTITUDE"].yaw
    js.run(1.0)
    assert abs(wrap(js.latest["ATTITUDE"].yaw - heading)) < math.radians(1.0)  # the heading holds

    # fly north with 60 % pitch: MPC_VEL_MANUAL x the curve, 3.25 m/s along the heading
    js.sticks = (600, 0, 500, 0)
    js.run(4.0)  # MPC_POS_MODE 4: the velocity setpoint settles with a 1.7 s time constant (12 s simulated)
    vel = []
    js.run(0.8, sample=lambda x: vel.append((x.vx, x.vy)) if x.get_type() == "LOCAL_POSITION_NED" else None)
    vn, ve = sum(v[0] for v in vel) / len(vel), sum(v[1] for v in vel) / len(vel)
    assert math.hypot(vn, ve) == pytest.approx(10.0 * curve(0.6), abs=0.1)
    assert abs(wrap(math.atan2(ve, vn) - heading)) < math.radians(3.0) and vn > 3.0

    # centred: it brakes and holds where it stopped
    js.sticks = (0, 0, 500, 0)
    released = js.pos
    js.run(4.0)
    stop = js.pos
    assert math.hypot(stop.vx, stop.vy) < 0.1
    assert math.dist((released.x, released.y), (stop.x, stop.y)) < 5.0
    js.run(1.5)
    assert math.dist((stop.x, stop.y, stop.z), (js.pos.x, js.pos.y, js.pos.z)) < 0.15

    # bad input is refused with a reason and does not count as input
    js.sticks = (0, 0, -200, 0)
    js.run(0.3)
    assert js.said("z=-200 outside [0, 1000]")

    # no (good) sticks for COM_RC_LOSS_T: the loss failsafe (NAV_RCL_ACT 2, return) runs
    js.sending = False
    assert js.run(10.0, until=lambda j: j.said("Failsafe activated: manual control lost, returning"))
    assert js.said("Manual control lost")
    assert js.run(5.0, until=lambda j: j.latest["HEARTBEAT"].custom_mode == RTL)
    js.sticks, js.sending = (0, 0, 500, 0), True
    assert js.run(5.0, until=lambda j: j.said("Manual control regained after"))

    # altitude mode: half pitch stick tilts the nose down by atan(0.5 tan MPC_MAN_TILT_MAX) = 19.3 deg
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 2, 0) == m.MAV_RESULT_ACCEPTED
    assert js.run(5.0, until=lambda j: j.latest["HEARTBEAT"].custom_mode == ALTCTL)
    js.run(2.0)  # RTL's climb braked and the altitude locked
    z0 = js.pos.z
    js.sticks = (500, 0, 500, 0)
    js.run(0.5)
    pitch = []
    js.run(0.3, sample=lambda x: pitch.append(x.pitch) if x.get_type() == "ATTITUDE" else None)
    want = math.degrees(math.atan(0.5 * math.tan(math.radians(35.0))))
    assert -math.degrees(sum(pitch) / len(pitch)) == pytest.approx(want, abs=1.5)
    assert abs(js.pos.z - z0) < 0.5
    c.close()


STABILIZED, ACRO = 7 << 16, 5 << 16


def _sim_time(js):
    return js.latest["ATTITUDE"].time_boot_ms * 1e-3


def _attitude_for(js, seconds, sticks):
    """Hold ``sticks`` for ``seconds`` of simulated time: the ATTITUDE samples (t s, roll, pitch, rates in deg)
    and the lowest height seen."""
    js.sticks = sticks
    rows, low = [], [math.inf]

    def sample(x):
        if x.get_type() == "ATTITUDE":
            rows.append((x.time_boot_ms * 1e-3, *(math.degrees(a) for a in (x.roll, x.pitch, x.rollspeed,
                                                                             x.pitchspeed, x.yawspeed))))  # fmt: skip
        elif x.get_type() == "LOCAL_POSITION_NED":
            low[0] = min(low[0], -x.z)

    js.run(1.0, until=lambda j: "ATTITUDE" in j.latest)
    end = _sim_time(js) + seconds
    assert js.run(seconds + 10.0, until=lambda j: _sim_time(j) >= end, sample=sample)
    return rows, low[0]


def test_stabilized_and_acro_with_pymavlink_sticks(procs):
    """QGC-style MANUAL_CONTROL at 20 Hz: STABILIZED's half pitch stick holds 0.5 MPC_MAN_TILT_MAX (17.5°) and
    the release levels the vehicle within 1.5 s; ACRO's 30 % roll stick turns at PX4's curve (MC_ACRO_R_MAX
    100°/s, linear: 30°/s) and the release holds the attitude; nothing crashes. Times are simulated."""
    c = _start(procs)
    assert _set(c, "COM_RC_LOSS_T", LOSS_T)[0] == pytest.approx(LOSS_T)
    js = Joystick(c)
    js.sticks = (0, 0, 250, 0)  # a quarter throttle
    js.run(0.5)
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 7, 0) == m.MAV_RESULT_ACCEPTED
    assert js.run(5.0, until=lambda j: "HEARTBEAT" in j.latest and j.latest["HEARTBEAT"].custom_mode == STABILIZED)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) != m.MAV_RESULT_ACCEPTED
    c.wait_text("arming refused: high throttle")  # PX4: "Arming denied: high throttle"
    js.sticks = (0, 0, 0, 0)
    js.run(0.3)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED

    # a little over the hover thrust (MPC_THR_CURVE 0: the centre is the hover thrust) up to 15 m, then centred
    js.sticks = (0, 0, 575, 0)
    assert js.run(30.0, until=lambda j: "LOCAL_POSITION_NED" in j.latest and j.pos.z < -15.0)
    rows, _ = _attitude_for(js, 2.0, (0, 0, 500, 0))
    assert math.hypot(rows[-1][1], rows[-1][2]) < 1.0

    # half pitch stick: the nose down by 0.5 x MPC_MAN_TILT_MAX, held
    rows, low = _attitude_for(js, 2.5, (500, 0, 500, 0))
    t0 = rows[0][0]
    held = [r[2] for r in rows if r[0] > t0 + 1.0]
    assert min(held) == pytest.approx(-17.5, abs=1.0) and max(held) == pytest.approx(-17.5, abs=1.0), held
    # released: level (tilt under 1°) within 1.5 s
    rows, low2 = _attitude_for(js, 3.0, (0, 0, 500, 0))
    t0 = rows[0][0]
    late = [math.hypot(r[1], r[2]) for r in rows if r[0] > t0 + 1.5]
    assert max(late) < 1.0, late
    level_at = next(r[0] for r in rows if math.hypot(r[1], r[2]) < 1.0) - t0
    print(f"stabilized: pitch {min(held):.2f}..{max(held):.2f} deg held; level after {level_at:.2f} s")

    # ACRO: 30 % roll stick rolls at PX4's curve; centred, the attitude holds
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 5, 0) == m.MAV_RESULT_ACCEPTED
    assert js.run(5.0, until=lambda j: j.latest["HEARTBEAT"].custom_mode == ACRO)
    rows, low3 = _attitude_for(js, 1.0, (0, 300, 500, 0))
    t0 = rows[0][0]
    rate = [r[3] for r in rows if r[0] > t0 + 0.5]
    assert sum(rate) / len(rate) == pytest.approx(30.0, rel=0.1), rate
    rows, low4 = _attitude_for(js, 2.0, (0, 0, 500, 0))
    t0 = rows[0][0]
    still = [max(abs(r[3]), abs(r[4]), abs(r[5])) for r in rows if r[0] > t0 + 0.5]
    assert max(still) < 5.0, still
    roll = [r[1] for r in rows if r[0] > t0 + 0.5]
    print(f"acro: {sum(rate) / len(rate):.2f} deg/s at 30 %; released: rates under {max(still):.2f} deg/s, "
          f"roll {min(roll):.1f}..{max(roll):.1f} deg")  # fmt: skip
    # roll back and level in STABILIZED: nothing crashed
    _attitude_for(js, 1.0, (0, -300, 500, 0))
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 7, 0) == m.MAV_RESULT_ACCEPTED
    rows, low5 = _attitude_for(js, 2.0, (0, 0, 500, 0))
    assert math.hypot(rows[-1][1], rows[-1][2]) < 1.0
    assert min(low, low2, low3, low4, low5) > 5.0 and js.latest["HEARTBEAT"].base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED

    # the joystick goes quiet: NAV_RCL_ACT's return, in STABILIZED as in every mode
    js.sending = False
    assert js.run(10.0, until=lambda j: j.said("Failsafe activated: manual control lost, returning"))
    c.close()


mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.manual_control.manual_control import ManualControlAsync  # noqa: E402
from mavsdk.asyncio.plugins.param.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

from tests.support.aio import first as _first  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402


class Sticks:
    """MAVSDK's set_manual_control_input at 20 Hz wall in a task (the plugin sends one MANUAL_CONTROL per call)."""

    def __init__(self, mc):
        self.mc = mc
        self.value = (0.0, 0.0, 0.5, 0.0)  # MAVSDK: x, y, r in [-1, 1], z in [0, 1]
        self.on = True
        self.task = asyncio.create_task(self._run())

    async def _run(self):
        while True:
            if self.on:
                await self.mc.set_manual_control_input(*self.value)
            await asyncio.sleep(0.05)


async def _mavsdk_flight(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        mc, param = ManualControlAsync(system), ParamAsync(system)
        await _first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_armable, 30)
        await param.set_param_float("COM_RC_LOSS_T", LOSS_T)
        sticks = Sticks(mc)
        await asyncio.sleep(0.5)
        await mc.start_position_control()  # DO_SET_MODE POSCTL; MAVSDK needs input flowing first
        await _first(telemetry.subscribe_flight_mode(), lambda f: f == FlightMode.POSCTL, 10)
        await action.arm()
        sticks.value = (0.0, 0.0, 0.9, 0.0)  # throttle 0.8 zero-centred; the rate is read past the climb transient
        await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 5.0, 30)
        vz = await _first(telemetry.subscribe_position_velocity_ned(), lambda pv: True, 5)
        assert -vz.velocity.down_m_s == pytest.approx(3.0 * curve(0.8), abs=0.15)
        sticks.value = (0.0, -0.6, 0.5, 0.0)  # roll left at 60 %
        await asyncio.sleep(3.0)
        pv = await _first(telemetry.subscribe_position_velocity_ned(), lambda pv: True, 5)
        v = pv.velocity
        assert math.hypot(v.north_m_s, v.east_m_s) == pytest.approx(10.0 * curve(0.6), abs=0.15)
        sticks.on = False  # the joystick goes quiet: NAV_RCL_ACT's return
        await _first(telemetry.subscribe_flight_mode(), lambda f: f == FlightMode.RETURN_TO_LAUNCH, 15)
        sticks.task.cancel()


def test_mavsdk_manual_control_plugin_flies_position_mode(procs):
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "200", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_mavsdk_flight(up), 120))
