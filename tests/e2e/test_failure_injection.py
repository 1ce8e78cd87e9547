"""MAV_CMD_INJECT_FAILURE end to end, as PX4 SITL takes it: real simulator and autopilot processes over Zenoh, pymavlink
and MAVSDK's failure plugin over UDP. The failure travels to the simulator as one MAVLink frame on its Zenoh key;
what follows (health bits, status texts, the failsafe's mode) comes back over MAVLink."""

import asyncio
import threading
import time

import pytest

from tests.support.mavlink import NAN, _set, _start, m

LAND_MODE = (4 << 16) | (6 << 24)  # PX4 AUTO.LAND
RTL_MODE = (4 << 16) | (5 << 24)


def _inject(c, unit, kind, instance=0, value=NAN):
    return c.command(m.MAV_CMD_INJECT_FAILURE, unit, kind, instance, value)


def _take_off(c, altitude=2.5):
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, altitude) == m.MAV_RESULT_ACCEPTED
    c.wait_text("takeoff complete", 60)


def test_gps_off_in_flight_clears_its_health_bit_and_the_vehicle_descends_and_disarms(procs):
    c = _start(procs)  # the px4 profile: its estimator dead-reckons, then descends level (PX4's Descend)
    assert _set(c, "SYS_FAILURE_EN", 1, m.MAV_PARAM_TYPE_INT32)[0] == 1  # PX4 SITL boots with it on
    _take_off(c)
    assert _inject(c, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_OFF) == m.MAV_RESULT_ACCEPTED
    c.wait_text("GPS #0 fail: TIMEOUT", 30)
    c.recv(["SYS_STATUS"], 10, cond=lambda s: not s.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_GPS)
    c.recv(["HEARTBEAT"], 60, cond=lambda h: h.custom_mode == LAND_MODE and h.get_srcSystem() == 1)
    assert any("no global position" in t for t in c.texts)
    c.recv(["HEARTBEAT"], 90, cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED and h.get_srcSystem() == 1)
    assert _inject(c, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_OK) == m.MAV_RESULT_ACCEPTED
    c.wait_text("GPS recovered", 30)


def test_refusals_say_why(client):
    c = client
    assert _inject(c, m.FAILURE_UNIT_SENSOR_AIRSPEED, m.FAILURE_TYPE_OFF) == m.MAV_RESULT_UNSUPPORTED
    assert _inject(c, m.FAILURE_UNIT_SENSOR_MAG, m.FAILURE_TYPE_WRONG) == m.MAV_RESULT_UNSUPPORTED
    assert _inject(c, m.FAILURE_UNIT_SYSTEM_MOTOR, m.FAILURE_TYPE_OFF, 9) == m.MAV_RESULT_UNSUPPORTED
    c.wait_text("motor has no instance 9")
    assert _set(c, "SYS_FAILURE_EN", 0, m.MAV_PARAM_TYPE_INT32)[0] == 0
    assert _inject(c, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_OFF) == m.MAV_RESULT_DENIED
    c.wait_text("SYS_FAILURE_EN = 0")


def test_mavlink_outage_acks_then_goes_silent_and_the_gcs_loss_failsafe_runs(client):
    c = client
    stop = threading.Event()

    def heartbeats():  # a ground station's 1 Hz heartbeat, so the vehicle supervises this link
        while not stop.is_set():
            c.conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)
            stop.wait(0.5)

    beat = threading.Thread(target=heartbeats, daemon=True)
    beat.start()
    try:
        assert _set(c, "COM_DL_LOSS_T", 1.0)[0] == 1.0
        _take_off(c)
        assert _inject(c, m.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, m.FAILURE_TYPE_OFF, 0, 4.0) == m.MAV_RESULT_ACCEPTED
        t_ack = time.monotonic()
        assert c.conn.recv_match(blocking=True, timeout=1.5) is None  # ACK first, then nothing at all
        back = c.recv(["HEARTBEAT"], 30, cond=lambda h: h.get_srcSystem() == 1)
        assert time.monotonic() - t_ack > 1.5
        # the link-loss failsafe (NAV_DLL_ACT 2) ran during the silence: RTL, which lands at once over home
        assert back.custom_mode in (RTL_MODE, LAND_MODE)
        c.wait_text("ground station lost for 1 s: RTL", 10)
        c.wait_text("MAVLink outage over", 10)
    finally:
        stop.set()
        beat.join()


def _gyro_after_ack(c, kind, value=NAN, count=8):
    """Inject a gyro failure and return the gyro (mrad/s) of the ``count`` SCALED_IMU that arrive after its ACK."""
    c.conn.mav.command_long_send(1, 1, m.MAV_CMD_INJECT_FAILURE, 0, m.FAILURE_UNIT_SENSOR_GYRO, kind, 1, value, 0, 0, 0)
    ack = c.recv(["COMMAND_ACK"], cond=lambda a: a.command == m.MAV_CMD_INJECT_FAILURE)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    return [(s.xgyro, s.ygyro, s.zgyro) for s in (c.recv(["SCALED_IMU"]) for _ in range(count))]


def test_every_scaled_imu_after_the_ack_shows_the_injected_noise_and_none_after_ok(client):
    """PX4's suite records SCALED_IMU from the ACK on and asks that the noise is in it, then gone: the ACK of a
    failure the simulator applies comes once it is in the samples, not a step or two before."""
    c = client
    assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_SCALED_IMU, 10_000) == m.MAV_RESULT_ACCEPTED
    at_rest = [c.recv(["SCALED_IMU"]) for _ in range(10)]  # on the ground: the gyro reads its bias
    rest = [sorted(getattr(s, f) for s in at_rest)[5] for f in ("xgyro", "ygyro", "zgyro")]

    def off_rest(g):
        return max(abs(g[i] - rest[i]) for i in range(3))

    for _ in range(3):
        noisy = _gyro_after_ack(c, m.FAILURE_TYPE_GARBAGE, 2.0)  # σ 2 rad/s: |noise| < 0.1 on three axes is 6e-5
        assert all(off_rest(g) > 100 for g in noisy), (rest, noisy)
        clean = _gyro_after_ack(c, m.FAILURE_TYPE_OK)
        assert all(off_rest(g) < 20 for g in clean), (rest, clean)  # the sensor's own noise is 1 mrad/s


mavsdk = pytest.importorskip("mavsdk")


async def _mavsdk_failures(port):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.failure.failure import FailureAsync
    from mavsdk.asyncio.plugins.param.param import ParamAsync
    from mavsdk.plugins.failure import FailureError, FailureType, FailureUnit
    from mavsdk.plugins.param import ParamError

    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        param, failure = ParamAsync(system), FailureAsync(system)
        await param.set_param_int("SYS_FAILURE_EN", 1)  # what PX4 test suites do first
        assert await param.get_param_int("SYS_FAILURE_EN") == 1
        await failure.inject(FailureUnit.SENSOR_BARO, FailureType.STUCK, 0)
        await failure.inject(FailureUnit.SYSTEM_BATTERY, FailureType.WRONG, 0)
        with pytest.raises(FailureError) as exc:
            await failure.inject(FailureUnit.SENSOR_AIRSPEED, FailureType.OFF, 0)
        assert "UNSUPPORTED" in str(exc.value).upper()
        # PX4's test_reject_mid_air_when_disabled: the plugin learns SYS_FAILURE_EN = 0 from the PARAM_VALUE the
        # vehicle sends to every link after the change, and answers DISABLED without sending the command
        await param.set_param_int("SYS_FAILURE_EN", 0)
        await asyncio.sleep(0.5)
        with pytest.raises(FailureError) as exc:
            await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)
        assert "DISABLED" in str(exc.value).upper()
        # an unknown name: PARAM_ERROR DOES_NOT_EXIST ends MAVSDK's request at once, no retries to a timeout
        t0 = time.monotonic()
        with pytest.raises(ParamError) as perr:
            await param.get_param_float("NO_SUCH_PARAM")
        assert "TIMEOUT" not in str(perr.value).upper() and time.monotonic() - t0 < 2.0
        with pytest.raises(ParamError) as perr:
            await param.set_param_float("NO_SUCH_PARAM", 1.0)
        assert "TIMEOUT" not in str(perr.value).upper()


def test_mavsdk_failure_plugin(procs):
    from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "120", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_mavsdk_failures(up), 120))
