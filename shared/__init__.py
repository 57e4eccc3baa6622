"""INUS shared library: message contracts, the MQTT bus, geometry and protocols."""
