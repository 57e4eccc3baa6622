"""Operator commands: zoom, point, start and stop tracking; sent on MQTT, audited, acknowledged."""
