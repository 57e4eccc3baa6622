"""The events service: object events sent on to TAK clients as Cursor-on-Target XML (UDP or TCP)."""
