"""Zones: GeoJSON polygons with class filters, dwell time, speed limit and severity; edited by officers, audited."""
