"""Acceptance tests: the stack `make demo` starts, driven as an officer, a C2 client and an MQTT consumer do."""
