"""The simulator's side of one vehicle: plant, disturbances and sensors, stepped in lockstep with a controller.

``sensor_messages()`` gives the messages for the current step k (stamped t_k); ``apply()`` takes the actuator
message answering step k, logs step k and integrates to k + 1. The in-process runner and the Zenoh process share
this class, so both integrate exactly the same way.
"""

from __future__ import annotations

from autopilot.common.compiled import python_class
from autopilot.common.failures import SIMULATOR_UNITS, Failure
from autopilot.common.linalg3 import ZERO3
from autopilot.common.simlink.messages import ActuatorControls, ControllerState, HilGps, HilSensor, Message, Odometry
from sim import aero
from sim.disturbances import Disturbances
from sim.failures import FailureSet
from sim.flightlog import FlightLog
from sim.plant import Plant, PlantState, StepResult
from sim.scenario import Scenario
from sim.sensors import Sensors
from sim.wind import Wind


@python_class
class LockstepError(RuntimeError):
    """An actuator message that does not answer the step being simulated."""


class Simulation:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        dt = scenario.control_period
        self.dt_us = round(dt * 1e6)
        self.plant = Plant(scenario.vehicle, dt, scenario.substeps)
        self.disturbances = Disturbances(scenario.disturbances, scenario.seed)
        self.sensors = Sensors(scenario.sensors, scenario.home, dt)
        st = scenario.initial.plant_state()
        self.wind = Wind(scenario.wind, scenario.seed, dt, -st.position[2]) if scenario.wind is not None else None
        self.air = ZERO3  # NED velocity of the air at the vehicle over the current step (logged)
        g = scenario.vehicle.gravity
        if not st.on_ground:
            # Starting in the air: rotors at hover speed, so the first step is not a free fall.
            w = (scenario.vehicle.hover_thrust / (4.0 * scenario.vehicle.kf)) ** 0.5
            st = PlantState(st.position, st.velocity, st.q, st.omega, (w, w, w, w), False)
        self.current = StepResult(st, (0.0, 0.0, -g), ZERO3)
        self.k = 0
        self.failures = FailureSet(scenario.seed)
        self._scheduled = [s for s in scenario.faults if s.failure.unit in SIMULATOR_UNITS]
        self.log = FlightLog()

    @property
    def time_usec(self) -> int:
        return self.k * self.dt_us

    @property
    def done(self) -> bool:
        return self.k >= self.scenario.steps

    @property
    def state(self) -> PlantState:
        return self.current.state

    def inject(self, f: Failure, source: str = "mavlink") -> None:
        """Put a failure in force from the current step on (sensors from this step's messages, motors from this
        step's integration)."""
        self.failures.apply(f, self.k * self.scenario.control_period, source)

    def sensor_messages(self) -> list[Message]:
        """Step k's messages in publication order: HIL_GPS when due, ODOMETRY, and HIL_SENSOR last (the
        controller steps when it arrives, so everything else of that step is already there)."""
        r, t_us = self.current, self.k * self.dt_us
        while self._scheduled and self._scheduled[0].at <= self.k * self.scenario.control_period + 1e-9:
            self.inject(self._scheduled.pop(0).failure, "scenario")
        sensors = self.sensors
        imu = sensors.imu(r)
        msgs: list[Message] = []
        fs = self.failures
        if sensors.gps_due(t_us):
            gps = sensors.gps(r)
            p = gps.position
            fix = fs.gps_fix(HilGps(t_us, p.lat, p.lon, p.alt, gps.velocity, gps.eph, gps.epv))
            if fix is not None:
                msgs.append(fix)
        st = r.state
        msgs.append(Odometry(t_us, st.position, st.q, st.velocity, st.omega))
        msgs.append(
            fs.sensor(
                HilSensor(t_us, imu.accel, imu.gyro, imu.mag, imu.abs_pressure, imu.pressure_alt, imu.temperature)
            )
        )
        return msgs

    def apply(self, act: ActuatorControls, controller_state: ControllerState | None = None) -> None:
        k, sc = self.k, self.scenario
        if act.time_usec != k * self.dt_us:
            raise LockstepError(f"actuator message for t={act.time_usec} µs while simulating t={self.time_usec} µs")
        wmax = sc.vehicle.omega_max
        motors = act.motors if act.armed else (0.0, 0.0, 0.0, 0.0)
        # NaN or out-of-range commands are clipped to [0, 1] (a NaN reads as 0: the motor stops)
        m0, m1, m2, m3 = motors
        cmd = self.failures.motor_commands(
            (
                min(1.0, m0) * wmax if m0 > 0.0 else 0.0,
                min(1.0, m1) * wmax if m1 > 0.0 else 0.0,
                min(1.0, m2) * wmax if m2 > 0.0 else 0.0,
                min(1.0, m3) * wmax if m3 > 0.0 else 0.0,
            )
        )
        st = self.current.state
        if self.wind is not None:
            self.air = self.wind.sample(-st.position[2])
        t = k * sc.control_period
        self.log.append(
            t, st, tuple(motors), controller_state.values if controller_state is not None else None, self.air
        )
        force, torque = self.disturbances.sample(t)
        if self.wind is not None:
            # The air's force and moment at the step's start, held over the step like the disturbances (their
            # time scales, m/k ≈ 5 s and longer, dwarf the 10 ms step)
            fa, ta = aero.wrench(
                self.scenario.aero, self.scenario.vehicle, st.q, st.velocity, st.omega, st.rotors, self.air
            )
            force = (force[0] + fa[0], force[1] + fa[1], force[2] + fa[2])
            torque = (torque[0] + ta[0], torque[1] + ta[1], torque[2] + ta[2])
        self.current = self.plant.step(st, cmd, force, torque)
        self.k += 1
