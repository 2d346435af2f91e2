"""Settings: defaults of the embedded set-up, and one clear line for every bad value."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from vesselmotion.settings import Settings, SettingsError, load_settings

GOOD_SECRET = "q8Jf2LxV0pZr7Ts4Nw1Yb6Hc9Ke3Ma5Ud"  # 34 characters, 30+ distinct


def test_embedded_defaults_live_under_the_data_dir(clean_env: Path) -> None:
    settings = load_settings()
    data = clean_env / "data"
    assert settings.environment == "embedded"
    assert settings.data_dir == data
    assert settings.database_url == f"sqlite:///{data / 'vesselmotion.db'}"
    assert settings.broker_url.startswith("filesystem://")
    assert settings.result_backend == f"file://{data / 'celery' / 'results'}"
    assert settings.redis_url is None
    assert settings.max_upload_bytes == 2 * 1024**3


def test_embedded_secret_is_generated_once_and_kept_private(clean_env: Path) -> None:
    first = load_settings().secret_key.get_secret_value()
    second = load_settings().secret_key.get_secret_value()
    path = clean_env / "data" / "secret_key"
    assert first == second == path.read_text().strip()
    assert len(first) >= 32
    assert stat.S_IMODE(path.stat().st_mode) == 0o600


def test_environment_variables_and_env_file_are_read(clean_env: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    (clean_env / ".env").write_text("VM_MAX_UPLOAD_BYTES=1000\nPOSTGRES_PASSWORD=x\n")
    monkeypatch.setenv("VM_DATA_DIR", str(clean_env / "elsewhere"))
    settings = load_settings()
    assert settings.max_upload_bytes == 1000
    assert settings.data_dir == clean_env / "elsewhere"


def test_empty_variable_means_unset(clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VM_SECRET_KEY", "")
    monkeypatch.setenv("VM_MAX_UPLOAD_BYTES", "")
    settings = load_settings()
    assert settings.max_upload_bytes == 2 * 1024**3
    assert (clean_env / "data" / "secret_key").read_text().strip() == (
        settings.secret_key.get_secret_value())


def test_redis_broker_defaults_its_result_backend_to_the_same_server(clean_env: Path) -> None:
    settings = load_settings(broker_url="redis://queue:6379/0")
    assert settings.result_backend == "redis://queue:6379/0"


def test_docker_style_postgres_url_gets_the_psycopg_driver(clean_env: Path) -> None:
    settings = load_settings(database_url="postgres://u:p@db:5432/vm")
    assert settings.database_url == "postgresql+psycopg://u:p@db:5432/vm"


def test_production_accepts_a_real_secret(clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VM_ENVIRONMENT", "production")
    monkeypatch.setenv("VM_SECRET_KEY", GOOD_SECRET)
    settings = load_settings()
    assert settings.secret_key.get_secret_value() == GOOD_SECRET
    assert GOOD_SECRET not in repr(settings)
    assert not (clean_env / "data" / "secret_key").exists()


BAD_VALUES = [
    # (variables, the variable the message must name, words the message must contain)
    ({"VM_MAX_UPLOAD_BYTES": "lots"}, "VM_MAX_UPLOAD_BYTES", "integer"),
    ({"VM_MAX_UPLOAD_BYTES": "0"}, "VM_MAX_UPLOAD_BYTES", "greater than 0"),
    ({"VM_WORKER_PING_TIMEOUT_S": "-1"}, "VM_WORKER_PING_TIMEOUT_S", "greater than 0"),
    ({"VM_ENVIRONMENT": "staging"}, "VM_ENVIRONMENT", "embedded"),
    ({"VM_DATABASE_URL": "mysql://db/vm"}, "VM_DATABASE_URL", "not supported"),
    ({"VM_DATABASE_URL": "just-a-word"}, "VM_DATABASE_URL", "not supported"),
    ({"VM_BROKER_URL": "amqp://mq//"}, "VM_BROKER_URL", "not supported"),
    ({"VM_RESULT_BACKEND": "mongodb://x"}, "VM_RESULT_BACKEND", "not supported"),
    ({"VM_REDIS_URL": "http://cache"}, "VM_REDIS_URL", "not supported"),
    ({"VM_SECRET_KEY": "   "}, "VM_SECRET_KEY", "empty"),
    ({"VM_ENVIRONMENT": "production", "VM_SECRET_KEY": ""}, "VM_SECRET_KEY", "required"),
    ({"VM_SECRET_KEY": "change-me"}, "VM_SECRET_KEY", "placeholder"),
    ({"VM_SECRET_KEY": "secret"}, "VM_SECRET_KEY", "placeholder"),
    ({"VM_SECRET_KEY": "changeme-changeme-changeme-changeme"}, "VM_SECRET_KEY", "placeholder"),
    ({"VM_SECRET_KEY": "Sh0rt-but-random"}, "VM_SECRET_KEY", "too short (16 characters"),
    ({"VM_SECRET_KEY": "ab" * 20}, "VM_SECRET_KEY", "distinct"),
    ({"VM_ENVIRONMENT": "production"}, "VM_SECRET_KEY", "required"),
    ({"VM_ENVIRONMENT": "production", "VM_SECRET_KEY": "changeme"},
     "VM_SECRET_KEY", "placeholder"),
    ({"VM_DATABSE_URL": "sqlite:///x.db"}, "VM_DATABSE_URL", "unknown variable"),
]


@pytest.mark.parametrize(("variables", "named", "words"), BAD_VALUES,
                         ids=[f"{n}-{w}" for _, n, w in BAD_VALUES])
def test_bad_value_gives_one_line_naming_the_variable(
        clean_env: Path, monkeypatch: pytest.MonkeyPatch,
        variables: dict[str, str], named: str, words: str) -> None:
    for key, value in variables.items():
        monkeypatch.setenv(key, value)
    with pytest.raises(SettingsError) as caught:
        load_settings()
    message = str(caught.value)
    assert "\n" not in message
    assert named in message
    assert words in message


def test_unknown_variable_in_env_file_is_refused(clean_env: Path) -> None:
    (clean_env / ".env").write_text("VM_SECRT_KEY=abc\n")
    with pytest.raises(SettingsError, match="unknown variable VM_SECRT_KEY"):
        load_settings()


def test_secret_never_appears_in_the_message(clean_env: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VM_SECRET_KEY", "my-own-short-pw")
    with pytest.raises(SettingsError) as caught:
        load_settings()
    assert "my-own-short-pw" not in str(caught.value)


def test_test_suite_variables_are_not_unknown(clean_env: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VM_TEST_POSTGRES_URL", "postgresql+psycopg://x/y")
    monkeypatch.setenv("VM_REQUIRE_SERVICES", "1")
    assert isinstance(load_settings(), Settings)


def test_unusable_generated_secret_file_is_reported(clean_env: Path) -> None:
    (clean_env / "data").mkdir()
    (clean_env / "data" / "secret_key").write_text("short\n")
    with pytest.raises(SettingsError, match="VM_SECRET_KEY is unset and .*secret_key"):
        load_settings()


@pytest.mark.parametrize("command", [["serve"], ["db", "upgrade"]])
def test_cli_stops_with_one_line_and_status_2(clean_env: Path, command: list[str]) -> None:
    env = {**os.environ, "VM_MAX_UPLOAD_BYTES": "many"}
    cli = str(Path(sys.executable).with_name("vesselmotion"))
    done = subprocess.run([cli, *command], env=env,
                          capture_output=True, text=True, timeout=60, cwd=clean_env)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("error: invalid configuration: VM_MAX_UPLOAD_BYTES")
