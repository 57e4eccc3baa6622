"""Tracks: single-object tracks with state, position, speed, heading and trajectory."""
