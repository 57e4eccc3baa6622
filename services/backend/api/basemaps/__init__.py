"""Base layers: the offline tile sets of the operator's folders (MBTiles, PMTiles, GeoTIFF) and their tiles."""
