"""Events: localized objects (per-frame fixes on the ground) with filters, GeoJSON and CSV."""
