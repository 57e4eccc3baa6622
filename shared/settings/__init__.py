"""Platform-wide settings: the development/production mode, secrets from ``*_FILE`` files, secret strength."""

from shared.settings.base import Mode, PlatformSettings, current_mode, env_name
from shared.settings.secret_files import FILE_SUFFIX, SecretFileError, read_secret_file
from shared.settings.strength import MIN_SECRET_LENGTH, uri_credentials_problem, weakness

__all__ = [
    "FILE_SUFFIX",
    "MIN_SECRET_LENGTH",
    "Mode",
    "PlatformSettings",
    "SecretFileError",
    "current_mode",
    "env_name",
    "read_secret_file",
    "uri_credentials_problem",
    "weakness",
]
