"""The live stream of the workstation: Server-Sent Events resumable with Last-Event-ID."""
