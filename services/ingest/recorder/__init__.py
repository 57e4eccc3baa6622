"""Recording: each H.264 camera remuxed into short MPEG-TS segments with its KLV, with retention and status."""
