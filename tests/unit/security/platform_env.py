"""The platform's environment variables, and a password every production check accepts (made up for tests)."""

from __future__ import annotations

PLATFORM_PREFIXES = ("INUS_", "MQTT_URL", "MONGO_URI")
STRONG = "Vq7-rT2p-Lm9x-Kd4s"
