"""Mosquitto configuration for INUS: accounts per role, password file, ACL, TLS certificate, config rendering."""
