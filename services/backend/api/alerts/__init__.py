"""Alerts raised by zones and asset outages: listed, streamed live, acknowledged by officers (audited)."""
