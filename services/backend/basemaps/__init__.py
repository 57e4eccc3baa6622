"""Offline base layers: MBTiles, PMTiles and GeoTIFF files dropped in a folder, served as XYZ tiles."""
