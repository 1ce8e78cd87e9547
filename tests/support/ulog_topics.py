"""The PX4 topics every flight's ULog must hold (Flight Review's and PlotJuggler's standard views read them),
plus the ASMC's own; with MANUAL_CONTROL, manual_control_setpoint too."""

FLIGHT_TOPICS = {
    "vehicle_attitude",
    "vehicle_attitude_setpoint",
    "vehicle_rates_setpoint",
    "vehicle_angular_velocity",
    "vehicle_local_position",
    "vehicle_local_position_setpoint",
    "vehicle_global_position",
    "vehicle_gps_position",
    "sensor_combined",
    "actuator_motors",
    "actuator_outputs",
    "vehicle_status",
    "battery_status",
    "position_setpoint_triplet",
    "failsafe_flags",
    "asmc_status",
}
