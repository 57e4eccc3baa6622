"""The live stream: channels over the store sequence, a hub that follows it, Server-Sent Events."""
