"""Flight modes as tasks: one module per mode, one registry row each (autopilot/modes/registry.py).

A task owns its mode's state and turns one :class:`~autopilot.modes.base.TaskInput` into one
:class:`~autopilot.modes.base.Setpoint` per step; the commander only arms, detects the landing and switches between
tasks. docs/architecture.md §7 has the recipe for adding a mode.
"""
