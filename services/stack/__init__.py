"""The local stack: broker, MongoDB-protocol server and every service as supervised child processes."""
