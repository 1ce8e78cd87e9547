"""The sensor and motor streams (HIGHRES_IMU, SCALED_IMU, SCALED_PRESSURE, SERVO_OUTPUT_RAW): each one's send()
against a real encoder writing into a buffer, decoded again; the flight controller keeping what they send; the
default rates per link kind (docs/px4-compatibility.md §1.2)."""

import math

import pytest

from autopilot.common.geo import DEFAULT_HOME, pressure_from_altitude
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.simlink.messages import ActuatorControls, HilSensor, Odometry
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mavlink.link import Endpoint, Link
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.mavlink.streams import highres_imu, scaled_imu, scaled_pressure, servo_output_raw
from autopilot.mavlink.streams.registry import STREAMS
from tests.support.mavlink_fakes import FakeSender
from tests.support.procs import udp_port

G0 = 9.80665
ALT = DEFAULT_HOME.alt
SENSOR = HilSensor(
    time_usec=12_345_678,
    accel=(0.12, -0.05, -9.81),
    gyro=(0.02, -0.01, 0.05),
    mag=(0.21, 0.01, 0.43),
    abs_pressure=pressure_from_altitude(ALT),
    pressure_alt=ALT,
    temperature=20.0,
)


def _telemetry(imu=SENSOR, actuators=None):
    return telemetry_from(FlightController(FlightControllerConfig()), None)._replace(imu=imu, actuators=actuators)


def _one(link: FakeSender, kind: str):
    (msg,) = link.sent(kind)
    return msg


def test_highres_imu_carries_the_sample_in_si_units_on_its_own_stamp():
    link = FakeSender()
    highres_imu.send(link.mav, _telemetry())
    h = _one(link, "HIGHRES_IMU")
    assert h.time_usec == SENSOR.time_usec
    assert (h.xacc, h.yacc, h.zacc) == pytest.approx(SENSOR.accel, abs=1e-6)
    assert math.sqrt(h.xacc**2 + h.yacc**2 + h.zacc**2) == pytest.approx(9.81, abs=0.01)  # gravity at rest
    assert (h.xgyro, h.ygyro, h.zgyro) == pytest.approx(SENSOR.gyro, abs=1e-6)
    assert (h.xmag, h.ymag, h.zmag) == pytest.approx(SENSOR.mag, abs=1e-6)
    assert h.abs_pressure == pytest.approx(955.0, abs=1.0) and h.pressure_alt == pytest.approx(ALT)
    assert h.temperature == pytest.approx(20.0) and h.diff_pressure == 0.0
    assert h.fields_updated == 0x1FFF  # acc, gyro, mag, pressures, pressure altitude, temperature


def test_a_sensor_that_is_off_shows_as_cleared_bits_and_nan_and_zero_in_scaled_imu():
    nan3 = (math.nan, math.nan, math.nan)
    off = SENSOR._replace(gyro=nan3, updated=0x1FFF & ~0b111000)  # HIL_SENSOR_UPDATED_X/Y/ZGYRO cleared
    link = FakeSender()
    highres_imu.send(link.mav, _telemetry(off))
    h = _one(link, "HIGHRES_IMU")
    assert h.fields_updated == 0x1FFF & ~0b111000 and math.isnan(h.xgyro)
    scaled_imu.send(link.mav, _telemetry(off))
    s = _one(link, "SCALED_IMU")
    assert (s.xgyro, s.ygyro, s.zgyro) == (0, 0, 0) and s.zacc == round(-9.81 * 1000 / G0)


def test_scaled_imu_is_in_milli_g_milliradians_per_second_and_milligauss():
    link = FakeSender()
    scaled_imu.send(link.mav, _telemetry())
    s = _one(link, "SCALED_IMU")
    assert s.time_boot_ms == SENSOR.time_usec // 1000
    assert (s.xacc, s.yacc, s.zacc) == (12, -5, -1000)  # 0.12, -0.05, -9.81 m/s² in mG
    assert (s.xgyro, s.ygyro, s.zgyro) == (20, -10, 50)
    assert (s.xmag, s.ymag, s.zmag) == (210, 10, 430)
    assert s.temperature == 2000  # cdegC


def test_scaled_imu_clamps_to_int16():
    link = FakeSender()
    scaled_imu.send(link.mav, _telemetry(SENSOR._replace(accel=(400.0, -400.0, math.inf), gyro=(40.0, 0.0, 0.0))))
    s = _one(link, "SCALED_IMU")
    assert (s.xacc, s.yacc, s.zacc, s.xgyro) == (32767, -32768, 32767, 32767)


def test_scaled_pressure_is_the_barometer_in_hpa_and_centidegrees():
    link = FakeSender()
    scaled_pressure.send(link.mav, _telemetry())
    p = _one(link, "SCALED_PRESSURE")
    assert p.time_boot_ms == SENSOR.time_usec // 1000
    assert p.press_abs == pytest.approx(pressure_from_altitude(ALT), abs=1e-3) and 950 < p.press_abs < 960
    assert p.press_diff == 0.0 and p.temperature == 2000


def test_servo_output_raw_maps_motor_commands_to_px4_sitl_pwm():
    link = FakeSender()
    armed = ActuatorControls(2_000_000, (0.0, 0.25, 1.0, 1.7), True)
    servo_output_raw.send(link.mav, _telemetry(actuators=armed))
    s = _one(link, "SERVO_OUTPUT_RAW")
    assert s.time_usec == 2_000_000 and s.port == 0
    assert (s.servo1_raw, s.servo2_raw, s.servo3_raw, s.servo4_raw) == (1000, 1250, 2000, 2000)  # clipped to 2000
    assert (s.servo5_raw, s.servo8_raw, s.servo9_raw, s.servo16_raw) == (0, 0, 0, 0)  # unused
    servo_output_raw.send(link.mav, _telemetry(actuators=ActuatorControls(3_000_000, (0.5, 0.5, math.nan, 0.5), True)))
    assert _one(link, "SERVO_OUTPUT_RAW").servo3_raw == 1000  # NaN commands no thrust
    servo_output_raw.send(link.mav, _telemetry(actuators=ActuatorControls(4_000_000, (0.0,) * 4, False)))
    s = _one(link, "SERVO_OUTPUT_RAW")
    assert (s.servo1_raw, s.servo2_raw, s.servo3_raw, s.servo4_raw) == (900,) * 4  # PX4's disarmed value


def test_nothing_is_sent_before_the_first_sample():
    link = FakeSender()
    t = _telemetry(imu=None, actuators=None)
    for mod in (highres_imu, scaled_imu, scaled_pressure, servo_output_raw):
        mod.send(link.mav, t)
    assert link.sent() == []


def test_the_flight_controller_keeps_the_last_sample_and_motor_outputs_for_the_snapshot():
    fc = FlightController(FlightControllerConfig())
    assert telemetry_from(fc, None).imu is None and telemetry_from(fc, None).actuators is None
    for k in range(3):
        t_us = k * 10_000
        sensor = SENSOR._replace(time_usec=t_us)
        truth = Odometry(t_us, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        out, _ = fc.step(sensor, None, truth)
    snap = telemetry_from(fc, None)
    assert snap.imu == sensor and snap.actuators == out
    assert snap.actuators.time_usec == 20_000 and not snap.actuators.armed


def test_default_rates_follow_px4_normal_and_onboard_and_requests_reach_them():
    ids = (
        m.MAVLINK_MSG_ID_HIGHRES_IMU,
        m.MAVLINK_MSG_ID_SCALED_IMU,
        m.MAVLINK_MSG_ID_SCALED_PRESSURE,
        m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
    )
    assert all(i in STREAMS for i in ids)
    gcs = Link(Endpoint(f"udpout:127.0.0.1:{udp_port()}", "gcs"), 1)
    api = Link(Endpoint(f"udpout:127.0.0.1:{udp_port()}", "api"), 1)
    try:
        assert [gcs.intervals[i] for i in ids] == [None, None, None, 1.0]
        assert [api.intervals[i] for i in ids] == [pytest.approx(0.02), None, None, pytest.approx(0.1)]
        assert gcs.set_interval(m.MAVLINK_MSG_ID_HIGHRES_IMU, 100_000)  # was DENIED: no such stream
        assert gcs.intervals[m.MAVLINK_MSG_ID_HIGHRES_IMU] == pytest.approx(0.1)
    finally:
        gcs.close()
        api.close()
