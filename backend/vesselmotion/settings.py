"""Service settings, read from ``VM_*`` environment variables and an optional ``.env`` file.

Two set-ups are chosen by settings alone (no code path exists for one and not the other):

- **embedded** (the default): SQLite (WAL) under ``VM_DATA_DIR`` and a Celery broker in
  folders under it (kombu's ``filesystem://`` transport, results in ``file://``), so one
  machine runs the API and workers without any server. A secret key is generated once and
  kept in ``<data_dir>/secret_key`` when none is given.
- **production**: PostgreSQL + Redis (broker, results, pub/sub), N workers. ``VM_SECRET_KEY``
  is required.

A bad value raises :class:`SettingsError` whose message is one line naming the variable;
the CLI prints it and exits with status 2.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit, urlunsplit

from pydantic import Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from .errors import VesselMotionError

__all__ = ["Settings", "SettingsError", "load_settings", "ENV_PREFIX", "env_name", "redact_url"]

ENV_PREFIX = "VM_"
# VM_ variables that belong to the test suite and CI, not to the service.
_FOREIGN_PREFIXES = ("VM_TEST_", "VM_BENCH_")
_FOREIGN_NAMES = frozenset({"VM_REQUIRE_SERVICES"})

_DATABASE_SCHEMES = ("sqlite", "sqlite+pysqlite", "postgresql+psycopg")
_BROKER_SCHEMES = ("filesystem", "redis", "rediss", "sqla+sqlite", "sqla+postgresql+psycopg")
_BACKEND_SCHEMES = ("file", "redis", "rediss", "db+sqlite", "db+postgresql+psycopg")
_PLACEHOLDER_WORDS = ("change-me", "changeme", "change_me", "changethis", "change-this",
                      "placeholder", "your-secret", "your_secret", "insecure")
_PLACEHOLDERS = frozenset({"secret", "password", "default", "dev", "test", "xxx", "todo"})
MIN_SECRET_CHARS = 32


class SettingsError(VesselMotionError):
    """A setting has a bad value; the message is one line that names the variable."""


def env_name(field: str) -> str:
    """The environment variable of a settings field (``database_url`` -> ``VM_DATABASE_URL``)."""
    return f"{ENV_PREFIX}{field.upper()}"


def redact_url(url: str) -> str:
    """``url`` with its password replaced by ``***`` (for logs and messages)."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    netloc = parts.netloc.replace(f":{parts.password}@", ":***@", 1)
    return urlunsplit(parts._replace(netloc=netloc))


def _scheme(url: str) -> str:
    return url.split("://", 1)[0].lower() if "://" in url else ""


def _check_scheme(name: str, url: str, allowed: tuple[str, ...]) -> str:
    url = url.strip()
    if _scheme(url) not in allowed:
        raise ValueError(f"{env_name(name)}: scheme {_scheme(url) or '(none)'!r} is not "
                         f"supported; use one of {', '.join(s + '://' for s in allowed)}")
    return url


def secret_problem(value: str) -> str | None:
    """Why ``value`` is not acceptable as a secret key, or None when it is."""
    low = value.strip().lower()
    if not low:
        return "is empty"
    if low in _PLACEHOLDERS or any(word in low for word in _PLACEHOLDER_WORDS):
        return "is a placeholder"
    if len(value) < MIN_SECRET_CHARS:
        return f"is too short ({len(value)} characters, need at least {MIN_SECRET_CHARS})"
    if len(set(value)) < 8:
        return "has fewer than 8 distinct characters"
    return None


class Settings(BaseSettings):
    """Everything the API, the workers and the migrations need to know.

    Defaults derive from ``data_dir`` (see the module docstring); every field can be set by
    ``VM_<FIELD>`` (e.g. ``VM_DATABASE_URL``) or in ``.env``.
    """

    # An empty variable (``VM_SECRET_KEY=`` as in .env.example) means "not set": the
    # default applies, and where there is none (a production secret) the error says so.
    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, env_file=".env",
                                      env_ignore_empty=True, extra="ignore",
                                      validate_default=True)

    environment: Literal["embedded", "production"] = "embedded"
    data_dir: Path = Path("data")
    database_url: str | None = None
    broker_url: str | None = None
    result_backend: str | None = None
    redis_url: str | None = Field(default=None, description="pub/sub; None = in-process")
    secret_key: SecretStr | None = None
    max_upload_bytes: int = Field(default=2 * 1024**3, gt=0)
    worker_ping_timeout_s: float = Field(default=2.0, gt=0, le=60)
    # Access (api/access.py): who may read without signing in; browser origins allowed by
    # CORS (comma-separated, none by default); how long a browser session lasts.
    anonymous_role: Literal["none", "viewer"] | None = Field(
        default=None, description="default: viewer when embedded, none in production")
    cors_origins: str = ""
    session_lifetime_s: float = Field(default=12 * 3600.0, gt=0, le=90 * 86400.0)
    # Alarms and webhooks (workers/alarms.py, workers/webhooks.py): the base of the dashboard
    # links in webhook payloads; one attempt's network timeout; the retry schedule's first
    # wait and its number of attempts (waits grow 3x, at most 7 h); how often workers look
    # for due deliveries.
    public_url: str = "http://127.0.0.1:8000"
    webhook_timeout_s: float = Field(default=15.0, gt=0, le=120)
    webhook_retry_first_s: float = Field(default=30.0, gt=0, le=7 * 3600.0)
    webhook_retry_attempts: int = Field(default=10, ge=1, le=50)
    webhook_poll_s: float = Field(default=5.0, gt=0, le=300)

    @field_validator("public_url")
    @classmethod
    def _public_url(cls, value: str) -> str:
        parts = urlsplit(value.strip())
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"{value!r} is not an http(s) URL; give the address the dashboard "
                             "is reached at, e.g. https://vm.example.org")
        return value.strip().rstrip("/")

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _cors_origins(cls, value: Any) -> str:
        items = value.split(",") if isinstance(value, str) else list(value or ())
        origins = [str(item).strip().rstrip("/") for item in items if str(item).strip()]
        for origin in origins:
            parts = urlsplit(origin)
            if parts.scheme not in ("http", "https") or not parts.netloc or parts.path:
                raise ValueError(f"{origin!r} is not an origin; "
                                 "give scheme://host[:port], comma-separated")
        return ",".join(origins)

    @field_validator("data_dir")
    @classmethod
    def _absolute_data_dir(cls, value: Path) -> Path:
        return value.expanduser().resolve()

    @field_validator("database_url")
    @classmethod
    def _database_url(cls, value: str | None) -> str | None:
        if value is None:
            return None
        value = value.strip()
        # Docker-style URLs name no driver; the project's only PostgreSQL driver is psycopg 3.
        for bare in ("postgres://", "postgresql://"):
            if value.startswith(bare):
                value = "postgresql+psycopg://" + value[len(bare):]
        return _check_scheme("database_url", value, _DATABASE_SCHEMES)

    @field_validator("broker_url")
    @classmethod
    def _broker_url(cls, value: str | None) -> str | None:
        return None if value is None else _check_scheme("broker_url", value, _BROKER_SCHEMES)

    @field_validator("result_backend")
    @classmethod
    def _result_backend(cls, value: str | None) -> str | None:
        if value is None:
            return None
        return _check_scheme("result_backend", value, _BACKEND_SCHEMES)

    @field_validator("redis_url")
    @classmethod
    def _redis_url(cls, value: str | None) -> str | None:
        if value is None or not value.strip():
            return None
        return _check_scheme("redis_url", value, ("redis", "rediss"))

    @model_validator(mode="after")
    def _fill_defaults(self) -> Settings:
        if self.database_url is None:
            self.database_url = f"sqlite:///{self.data_dir / 'vesselmotion.db'}"
        if self.broker_url is None:
            self.broker_url = "filesystem://localhost/"
        if self.result_backend is None:
            self.result_backend = _default_backend(self.broker_url, self.data_dir)
        self.secret_key = SecretStr(_resolve_secret(self))
        if self.anonymous_role is None:
            self.anonymous_role = "viewer" if self.environment == "embedded" else "none"
        return self

    @property
    def cors_origin_list(self) -> list[str]:
        """The origins of ``VM_CORS_ORIGINS`` (empty: no cross-origin request is allowed)."""
        return [o for o in self.cors_origins.split(",") if o]

    @property
    def celery_dir(self) -> Path:
        """Folders of the embedded broker and result store."""
        return self.data_dir / "celery"


def _default_backend(broker_url: str, data_dir: Path) -> str:
    scheme = _scheme(broker_url)
    if scheme in ("redis", "rediss"):
        return broker_url
    if scheme.startswith("sqla+"):
        return "db+" + broker_url[len("sqla+"):]
    return f"file://{data_dir / 'celery' / 'results'}"


def _resolve_secret(settings: Settings) -> str:
    name = env_name("secret_key")
    if settings.secret_key is not None:
        value = settings.secret_key.get_secret_value()
        problem = secret_problem(value)
        if problem:
            raise ValueError(f"{name} {problem}; set a random value, e.g. the output of "
                             "`python -c \"import secrets; print(secrets.token_urlsafe(48))\"`")
        return value
    if settings.environment != "embedded":
        raise ValueError(f"{name} is required when VM_ENVIRONMENT={settings.environment}; "
                         "set a random value of at least 32 characters")
    return _embedded_secret(settings.data_dir / "secret_key")


def _embedded_secret(path: Path) -> str:
    """Read the embedded set-up's generated secret, creating it (mode 0600) the first time."""
    if path.exists():
        value = path.read_text(encoding="utf-8").strip()
        if secret_problem(value) is None:
            return value
        raise ValueError(f"VM_SECRET_KEY is unset and {path} does not hold a usable key; "
                         "delete that file to have a new one generated")
    path.parent.mkdir(parents=True, exist_ok=True)
    value = secrets.token_urlsafe(48)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(value + "\n")
    return value


def _unknown_variables(env_file: str | Path | None) -> list[str]:
    known = {env_name(field) for field in Settings.model_fields}
    names = set(os.environ)
    if env_file is not None and Path(env_file).is_file():
        from dotenv import dotenv_values  # a pydantic-settings dependency

        names |= {key for key in dotenv_values(env_file) if key}
    return sorted(
        name for name in names
        if name.upper().startswith(ENV_PREFIX) and name.upper() not in known
        and name.upper() not in _FOREIGN_NAMES
        and not name.upper().startswith(_FOREIGN_PREFIXES)
    )


def _one_line(err: ValidationError) -> str:
    parts = []
    for item in err.errors(include_url=False):
        msg = str(item["msg"]).removeprefix("Value error, ")
        if item["loc"]:
            field = str(item["loc"][0])
            shown = "" if field == "secret_key" else f" (got {item.get('input')!r})"
            parts.append(f"{env_name(field)}: {msg}{shown}")
        else:
            parts.append(msg)
    return "invalid configuration: " + "; ".join(parts)


def load_settings(env_file: str | Path | None = ".env", **overrides: Any) -> Settings:
    """Read the settings, raising :class:`SettingsError` (one line) on any bad value.

    Parameters
    ----------
    env_file : path or None
        The dotenv file to read in addition to the environment (None: environment only).
    **overrides
        Field values that take precedence over the environment (used by tests and the CLI).
    """
    unknown = _unknown_variables(env_file)
    if unknown:
        known = ", ".join(env_name(f) for f in Settings.model_fields)
        raise SettingsError(f"invalid configuration: unknown variable {', '.join(unknown)}; "
                            f"known: {known}")
    try:
        return Settings(_env_file=env_file, **overrides)
    except ValidationError as err:
        raise SettingsError(_one_line(err)) from None
