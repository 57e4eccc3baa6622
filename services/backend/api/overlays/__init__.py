"""Overlays: KML, KMZ and GeoJSON imported as zones or reference layers; objects, tracks and zones exported."""
