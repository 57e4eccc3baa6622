"""Hostile input: property-based fuzzing of the payload parsers, the message handlers and the REST API."""
