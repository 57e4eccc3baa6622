"""Overlays in and out: KML, KMZ and GeoJSON files read into validated features, and written from them."""
