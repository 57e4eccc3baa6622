"""The MQTT bus library over paho-mqtt 2 (MQTT v5)."""

from shared.bus.client import Bus
from shared.bus.config import BusSettings
from shared.bus.delivery import Delivery, TransientError

__all__ = ["Bus", "BusSettings", "Delivery", "TransientError"]
