"""The back end: system of record (MongoDB), REST API, live stream, commands and users."""
