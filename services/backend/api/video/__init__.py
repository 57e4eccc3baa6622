"""Live video: the WHEP signalling proxy to the ingest instance that serves each camera."""
