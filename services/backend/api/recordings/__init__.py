"""Recordings: the segment index of each camera, clips out (MPEG-TS with KLV, MP4) and the objects seen."""
