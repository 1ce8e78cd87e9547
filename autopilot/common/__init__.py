"""The shared layer: what the simulator, the autopilot and the ground station all speak.

The link contract (``simlink``: Zenoh keys, the typed messages and their one MAVLink encoding, process plumbing),
frames and rotations (``linalg3``, ``rotations``), geodesy (``geo``), the vehicle description and mixer geometry
(``airframe``, ``mixer``), flight modes and their PX4 encoding (``modes``), mission items as they travel over
MAVLink (``mission``), MAVLink field codecs (``fields``), the ASMC telemetry names (``asmc_debug``) and the scenario
and mission-row file formats (``scenario_file``).

It imports nothing else of ``autopilot``: ``gcs`` imports only this layer, and ``sim`` imports this layer plus,
in its in-process runner alone, the flight controller and its configuration (docs/architecture.md; the rule is an
import-linter contract in pyproject.toml, checked in CI).
"""
