"""The events service: object events, tracks, USV obstacles and assets sent to TAK as Cursor-on-Target XML."""
