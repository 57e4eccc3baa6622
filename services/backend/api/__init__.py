"""The REST API under /api/v1, one folder per domain (models, service, routes)."""
