"""``python -m services.stack.probe SERVICE`` (or ``--asset NAME``): exit 0 when the retained state says online.

The container health check of every service image. It connects with the service's own bus settings
(``MQTT_URL``, ``INUS_MQTT_USERNAME``/``INUS_MQTT_PASSWORD``, ``INUS_MQTT_CA_FILE``) and reads
``service_availability(SERVICE, INSTANCE)``; the instance comes from ``--instance``, else from
``INUS_<SERVICE>_INSTANCE``, else ``0``. With ``--asset NAME`` it reads the asset's retained status instead
(the simulated assets' containers).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from services.stack.health import AvailabilityWatcher
from shared.bus import Bus, Delivery
from shared.bus.config import BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability
from shared.contracts.topics import TopicError, check_name


def default_instance(service: str) -> str:
    """The instance name a service reads from ``INUS_<SERVICE>_INSTANCE`` (``0`` when unset)."""
    return os.environ.get(f"INUS_{service.upper()}_INSTANCE", "0")


def probe(service: str, instance: str, settings: BusSettings, timeout_s: float) -> Availability | None:
    """The instance's retained availability, or None when none arrived within ``timeout_s``."""
    username, password = settings.credentials()
    watcher = AvailabilityWatcher(
        settings.host,
        settings.port,
        username=username,
        password=password,
        tls=settings.tls,
        ca_file=settings.ca_file,
    )
    watcher.start()
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            state = watcher.state(service, instance)
            if state is not None:
                return state
            time.sleep(0.05)
        return None
    finally:
        watcher.stop()


def probe_asset(asset: str, settings: BusSettings, timeout_s: float) -> Availability | None:
    """The asset's retained status, or None when none arrived within ``timeout_s``."""
    states: list[Availability] = []

    def on_status(delivery: Delivery) -> None:
        if isinstance(delivery.message, AssetStatus):
            states.append(delivery.message.state)

    bus = Bus(settings, service="probe", instance=f"asset-{asset}", presence=None, persistent=False)
    bus.subscribe(topics.asset_status(asset), on_status)
    bus.start()
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not states:
            time.sleep(0.05)
        return states[-1] if states else None
    finally:
        bus.stop()


def main(argv: list[str] | None = None) -> int:
    """0: online; 1: offline or not reported; 2: bad arguments or settings."""
    parser = argparse.ArgumentParser(prog="python -m services.stack.probe", description=__doc__.splitlines()[0])
    parser.add_argument("service", nargs="?", default="probe")
    parser.add_argument("--instance")
    parser.add_argument("--asset", help="check this asset's retained status instead of a service")
    parser.add_argument("--timeout", type=float, default=4.0, help="seconds to wait for the retained message")
    args = parser.parse_args(argv)
    try:
        service = check_name(args.service, "service")
        instance = check_name(args.instance or default_instance(service), "instance")
        settings = BusSettings()
    except (TopicError, ValueError) as exc:
        print(f"probe: {exc}", file=sys.stderr)
        return 2
    if args.asset:
        who = check_name(args.asset, "asset")
        state = probe_asset(who, settings, args.timeout)
    else:
        who = f"{service}/{instance}"
        state = probe(service, instance, settings, args.timeout)
    if state is Availability.ONLINE:
        return 0
    print(f"{who}: {state.value if state else 'no availability reported'}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
