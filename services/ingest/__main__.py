"""``python -m services.ingest``: run the ingest service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.ingest.assets_loader import AssetsFileError, load_assets
from services.ingest.config import IngestSettings
from services.ingest.service import IngestService
from shared.bus import BusSettings
from shared.runtime import run_service

logger = logging.getLogger("services.ingest")


def serve(settings: IngestSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Load the asset file, open the assets and serve until ``stop``, say offline; 1 where it cannot start."""
    try:
        loaded = load_assets(settings.assets_file)
    except AssetsFileError as exc:
        print(f"ingest: {exc}", file=sys.stderr)
        return 1
    try:
        service = IngestService(settings, bus_settings, loaded)
    except OSError as exc:
        print(f"ingest: cannot set up the assets (a UDP port in use?): {exc}", file=sys.stderr)
        return 1
    try:
        service.start()
    except OSError as exc:
        print(f"ingest: cannot start (the WHEP port in use?): {exc}", file=sys.stderr)
        service.stop()
        return 1
    try:
        service.run(stop)
    finally:
        service.stop()
    return 0


def main() -> int:
    """Run the service; exit 1 on a configuration error."""
    return run_service("ingest", IngestSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
