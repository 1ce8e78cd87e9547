"""Shared test helpers: an independent plant model for scipy's solve_ivp, and a cached paper flight."""

from __future__ import annotations

import functools

import numpy as np

from autopilot.common.airframe import Airframe
from autopilot.common.mixer import POSITION_SIGNS, SPIN


def reference_derivative(af: Airframe, force_dist=(0.0, 0.0, 0.0), torque_dist=(0.0, 0.0, 0.0)):
    """ẏ for y = [r, v, q, Ω, ω_rotors] written independently of sim.plant (numpy, matrices, rotor lag as ODE)."""
    J = np.diag(af.inertia)
    Jinv = np.linalg.inv(J)
    pos = np.array([[sx * af.arm_x, sy * af.arm_y, 0.0] for sx, sy in POSITION_SIGNS])
    fd, td = np.asarray(force_dist, float), np.asarray(torque_dist, float)

    def rhs(command):
        command = np.asarray(command, float)

        def f(_t, y):
            v, q, w, rot = y[3:6], y[6:10], y[10:13], y[13:17]
            qn = q / np.linalg.norm(q)
            qw, qx, qy, qz = qn
            R = np.array(
                [
                    [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                    [2 * (qx * qy + qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qw * qx)],
                    [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx**2 + qy**2)],
                ]
            )
            thrusts = af.kf * rot**2
            force_body = np.array([0.0, 0.0, -thrusts.sum()])
            torque = sum(np.cross(pos[i], [0.0, 0.0, -thrusts[i]]) for i in range(4))
            torque = torque + np.array([0.0, 0.0, af.yaw_moment_ratio * np.dot(SPIN, thrusts)])
            acc = np.array([0.0, 0.0, af.gravity]) + (R @ force_body + fd) / af.mass
            Om = np.array(
                [[0, -w[0], -w[1], -w[2]], [w[0], 0, w[2], -w[1]], [w[1], -w[2], 0, w[0]], [w[2], w[1], -w[0], 0]]
            )
            qd = 0.5 * Om @ q
            wd = Jinv @ (-np.cross(w, J @ w) + torque + td)
            rd = (command - rot) / af.motor_time_constant
            return np.concatenate([v, acc, qd, wd, rd])

        return f

    return rhs


@functools.lru_cache(maxsize=4)
def paper_flight(controller: str = "asmc"):
    from sim import runner, scenario

    return runner.fly(scenario.paper(), controller)
