"""Health, metrics, the OpenAPI document and the web workstation's static files."""
