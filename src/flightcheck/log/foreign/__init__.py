"""Logs of other autopilots (PX4 ULog, ArduPilot DataFlash, MAVLink tlog): read and reviewed."""
