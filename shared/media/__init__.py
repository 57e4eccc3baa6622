"""Video through PyAV: H.264 encoding and decoding, and MPEG-TS carrying H.264 with a MISB KLV data stream.

``h264``: the encoder settings every H.264 producer of the platform shares (the live encoder, the simulated
UAV), a decoder that turns damage into :class:`MediaError`, and what a browser can take as is.
``mpegts``: :class:`TsWriter` (STANAG 4609 arrangement: H.264 video and, beside it, a KLV data stream whose
packets carry the PTS of the frame they describe) and :class:`TsReader` (demuxing a file, a byte stream or
UDP datagrams into video and KLV units). ``udp``: datagram sink and source for a live transport stream.
"""

from shared.media.errors import MediaError, StreamTimeout

__all__ = ["MediaError", "StreamTimeout"]
