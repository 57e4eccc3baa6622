"""The ingest service: video and telemetry in, pose-aligned analysis frames and live WebRTC video out."""
