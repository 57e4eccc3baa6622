"""Camera geometry shared by the simulator (world to pixel) and localization (pixel to WGS84)."""
