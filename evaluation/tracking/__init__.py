"""Tracker evaluation: OTB/UAV123 and MOT sequences, synthetic ground truth, success/precision, MOTA/IDF1/HOTA."""
