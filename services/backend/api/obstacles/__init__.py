"""USV obstacles with filters and GeoJSON."""
