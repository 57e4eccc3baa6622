"""Fault tests against the real broker, database and stack: restarts, kills, slow consumers."""
