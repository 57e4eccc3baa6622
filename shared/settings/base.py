"""The settings base every platform process shares: its mode, secrets from files, refusal of weak ones."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import AliasChoices, Field, field_validator, model_validator
from pydantic.fields import FieldInfo
from pydantic_settings import BaseSettings, PydanticBaseSettingsSource, SettingsConfigDict

from shared.settings.secret_files import SecretFileSource, UnreadableSecret

Mode = Literal["development", "production"]
MODE_VARIABLE = "INUS_MODE"


def env_name(settings_cls: type[BaseSettings], field_name: str) -> str:
    """The environment variable a field is read from (its first alias, else prefix + name), upper-cased."""
    field: FieldInfo = settings_cls.model_fields[field_name]
    alias = field.validation_alias
    if isinstance(alias, AliasChoices):
        alias = next((choice for choice in alias.choices if isinstance(choice, str)), None)
    if isinstance(alias, str):
        return alias.upper()
    return (str(settings_cls.model_config.get("env_prefix", "")) + field_name).upper()


class PlatformSettings(BaseSettings):
    """Settings with a mode (``INUS_MODE``): production refuses what :meth:`production_problems` finds.

    Fields named in ``secret_fields`` may also come from the file that ``<VARIABLE>_FILE`` names.
    Errors never echo the input, so a refused password is not written to a log.
    """

    model_config = SettingsConfigDict(extra="forbid", populate_by_name=True, hide_input_in_errors=True)

    secret_fields: ClassVar[frozenset[str]] = frozenset()
    """Fields that may be read from ``<VARIABLE>_FILE``."""

    mode: Mode = Field(
        default="development",
        validation_alias=MODE_VARIABLE,
        title="development, or production: refuse to start with empty, default or weak secrets",
    )

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """Arguments, ``*_FILE`` secret files (refusing a variable also set directly), the environment, defaults."""
        return init_settings, SecretFileSource(settings_cls), env_settings, dotenv_settings, file_secret_settings

    @field_validator("*", mode="before")
    @classmethod
    def _secret_file_readable(cls, value: Any) -> Any:
        if isinstance(value, UnreadableSecret):
            raise ValueError(value.reason)
        return value

    @model_validator(mode="after")
    def _refuse_in_production(self) -> PlatformSettings:
        if self.mode != "production":
            return self
        problems = self.production_problems()
        if problems:
            raise ValueError(
                f"production mode ({MODE_VARIABLE}=production) refuses to start:\n    " + "\n    ".join(problems)
            )
        return self

    @property
    def production(self) -> bool:
        """Whether this process runs in production mode."""
        return self.mode == "production"

    def production_problems(self) -> list[str]:
        """What production mode refuses in these settings, each naming its variable (none here)."""
        return []


def current_mode() -> Mode:
    """The platform's mode from ``INUS_MODE`` (raises pydantic's ValidationError on an unknown value)."""
    return PlatformSettings().mode
