"""Tracking service: single-object trackers on the officer's box and persistent ids for detections."""
