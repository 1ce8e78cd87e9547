"""The MAVLink vehicle interface: one module per microservice (heartbeat and telemetry streams, commands, …)."""
