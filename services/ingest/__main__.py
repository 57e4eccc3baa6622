"""``python -m services.ingest``: run the ingest service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from pydantic import ValidationError

from services.ingest.assets_loader import AssetsFileError, load_assets
from services.ingest.config import IngestSettings
from services.ingest.service import IngestService
from shared.bus import BusSettings
from shared.runtime import configure_logging, stop_on_signals

logger = logging.getLogger("services.ingest")


def main() -> int:
    """Load the asset file, run, say offline on stop; exit 1 on a configuration error."""
    if not logging.getLogger().handlers:
        configure_logging()
    try:
        settings = IngestSettings()
        bus_settings = BusSettings()
        loaded = load_assets(settings.assets_file)
    except ValidationError as exc:
        print(f"ingest config error: {exc}", file=sys.stderr)
        return 1
    except AssetsFileError as exc:
        print(f"ingest: {exc}", file=sys.stderr)
        return 1
    stop = stop_on_signals(logger)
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


if __name__ == "__main__":
    sys.exit(main())
