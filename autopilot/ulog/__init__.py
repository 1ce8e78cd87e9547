"""PX4-style flight logs: the ULog logger and its topics (the format itself is autopilot/common/ulog.py)."""
