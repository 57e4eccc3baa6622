"""Secrets read from the file named by ``<VARIABLE>_FILE``, as Docker and Kubernetes mount them."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic_settings import EnvSettingsSource

if TYPE_CHECKING:
    from shared.settings.base import PlatformSettings

FILE_SUFFIX = "_FILE"
MAX_SECRET_BYTES = 64 * 1024


class SecretFileError(ValueError):
    """A ``*_FILE`` variable that cannot be used."""


def read_secret_file(path: str, variable: str) -> str:
    """The secret in ``path`` without its trailing line break; raises :class:`SecretFileError`."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SecretFileError(f"{variable}={path} cannot be read: {exc.strerror or exc}") from exc
    if len(data) > MAX_SECRET_BYTES:
        raise SecretFileError(f"{variable}={path} is larger than {MAX_SECRET_BYTES} bytes")
    try:
        return data.decode("utf-8").rstrip("\r\n")
    except UnicodeDecodeError as exc:
        raise SecretFileError(f"{variable}={path} is not UTF-8 text") from exc


class UnreadableSecret:
    """Stands in for a secret whose ``*_FILE`` could not be used, so validation reports it on its field."""

    def __init__(self, reason: str) -> None:
        self.reason = reason


class SecretFileSource(EnvSettingsSource):
    """Reads each of a settings class's ``secret_fields`` from ``<its variable>_FILE``.

    Setting both a variable and its ``_FILE`` is refused: which one wins would be a guess.
    """

    def __call__(self) -> dict[str, Any]:
        settings_cls: type[PlatformSettings] = self.settings_cls  # type: ignore[assignment]
        suffix = FILE_SUFFIX if self.case_sensitive else FILE_SUFFIX.lower()
        found: dict[str, Any] = {}
        for field_name in sorted(settings_cls.secret_fields):
            field = settings_cls.model_fields[field_name]
            for field_key, env_var, _ in self._extract_field_info(field, field_name):
                path = self.env_vars.get(env_var + suffix)
                if not path:
                    continue
                variable = (env_var + FILE_SUFFIX).upper()
                if self.env_vars.get(env_var):
                    found[field_key] = UnreadableSecret(f"set {env_var.upper()} or {variable}, not both")
                else:
                    try:
                        found[field_key] = read_secret_file(path, variable)
                    except SecretFileError as exc:
                        found[field_key] = UnreadableSecret(str(exc))
                break
        return found
