"""Assets (latest status and pose), their downsampled telemetry track, and service availability."""
