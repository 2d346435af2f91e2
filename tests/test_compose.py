"""docker-compose.yml (which cannot run here) refers only to things that exist.

The file is parsed; every build context, Dockerfile, command, module, CLI option and
VM_* variable it names is checked against the repository and the Settings.
"""

from __future__ import annotations

import importlib
import re
import shlex
from pathlib import Path

import pytest
import yaml

from vesselmotion.settings import Settings, env_name, load_settings

REPO = Path(__file__).resolve().parents[1]
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES = COMPOSE["services"]
APP_SERVICES = ["api", "worker"]
SETTINGS_VARIABLES = {env_name(field) for field in Settings.model_fields}
INTERPOLATION = re.compile(r"\$\{([A-Z_][A-Z0-9_]*)(?::?[?-][^}]*)?\}")


def _env_example() -> dict[str, str]:
    pairs = {}
    for line in (REPO / ".env.example").read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            key, _, value = line.partition("=")
            pairs[key.strip()] = value.strip()
    return pairs


def _interpolate(text: str, values: dict[str, str]) -> str:
    return INTERPOLATION.sub(lambda m: values[m.group(1)], text)


def _command(service: str) -> list[str]:
    command = SERVICES[service]["command"]
    return shlex.split(command) if isinstance(command, str) else list(command)


def test_the_services_exist_with_healthchecks() -> None:
    assert set(SERVICES) == {"postgres", "redis", "api", "worker", "streams"}
    for name, service in SERVICES.items():
        assert service.get("healthcheck", {}).get("test"), f"{name} has no healthcheck"


@pytest.mark.parametrize("service", APP_SERVICES)
def test_build_context_and_dockerfile_exist(service: str) -> None:
    build = SERVICES[service]["build"]
    context = REPO / build["context"]
    assert context.is_dir()
    assert (context / build.get("dockerfile", "Dockerfile")).is_file()


def test_dockerfile_copies_only_existing_paths() -> None:
    lines = (REPO / "Dockerfile").read_text().splitlines()
    copies = [shlex.split(line)[1:-1] for line in lines if line.startswith("COPY ")]
    assert copies, "the Dockerfile copies nothing"
    for sources in copies:
        for source in sources:
            assert (REPO / source).exists(), f"Dockerfile copies missing {source}"
    assert any("alembic.ini" in s for s in copies) and any("migrations" in s for s in copies)


def test_api_migrates_then_serves_with_valid_cli_options() -> None:
    from vesselmotion.cli import main

    command = _command("api")
    assert command[:2] == ["sh", "-c"]
    steps = [shlex.split(step) for step in command[2].split("&&")]
    assert steps[0] == ["alembic", "upgrade", "head"]
    serve = [word for word in steps[1] if word != "exec"]
    assert serve[:2] == ["vesselmotion", "serve"]
    # Parsing through click fails on an unknown option or a bad value.
    context = main.make_context("vesselmotion", serve[1:], resilient_parsing=False)
    sub = main.get_command(context, "serve")
    sub_context = sub.make_context("serve", serve[2:])
    assert (sub_context.params["host"], sub_context.params["port"]) == ("0.0.0.0", 8000)
    ports = SERVICES["api"]["ports"]
    assert any(str(p).endswith(":8000") for p in ports)


def test_alembic_config_points_at_the_migrations() -> None:
    from alembic.config import Config
    from alembic.script import ScriptDirectory

    config = Config(str(REPO / "alembic.ini"))
    assert ScriptDirectory.from_config(config).get_current_head() is not None


def test_worker_runs_the_project_celery_app_and_is_scalable() -> None:
    command = _command("worker")
    assert command[:2] == ["celery", "-A"]
    module = importlib.import_module(command[2])
    assert callable(module.create_celery)
    assert "worker" in command
    worker = SERVICES["worker"]
    assert "container_name" not in worker and "ports" not in worker
    health = " ".join(worker["healthcheck"]["test"])
    assert command[2] in health


@pytest.mark.parametrize("service", APP_SERVICES)
def test_environment_names_only_settings_and_passes_validation(
        service: str, clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    environment = SERVICES[service]["environment"]
    unknown = {k for k in environment if k.startswith("VM_")} - SETTINGS_VARIABLES
    assert not unknown, f"{service} sets variables the Settings do not know: {unknown}"
    values = {**_env_example(), "POSTGRES_PASSWORD": "pw1234",
              "VM_SECRET_KEY": "k2Jd8-Lq0vX_n4Rb7zT1-wY6cM9pE3sA5hF"}
    for key, value in {**values, **environment}.items():
        if key.startswith("VM_"):
            monkeypatch.setenv(key, _interpolate(str(value), values))
    settings = load_settings(env_file=None)
    assert settings.environment == "production"
    hosts = {re.search(r"@([\w-]+):", settings.database_url).group(1),
             re.search(r"//([\w-]+):", settings.broker_url).group(1),
             re.search(r"//([\w-]+):", settings.redis_url).group(1)}
    assert hosts <= set(SERVICES), f"URLs name hosts that are not services: {hosts}"


def test_env_example_defines_every_interpolated_variable_and_no_secret() -> None:
    text = (REPO / "docker-compose.yml").read_text()
    example = _env_example()
    assert set(INTERPOLATION.findall(text)) <= set(example)
    for key in ("POSTGRES_PASSWORD", "VM_SECRET_KEY"):
        assert example[key] == "", f".env.example must not hold a value for {key}"
    assert set(k for k in example if k.startswith("VM_")) <= SETTINGS_VARIABLES
    for service in APP_SERVICES:
        assert SERVICES[service]["env_file"] in (".env", [".env"])


def test_named_volumes_are_declared_and_data_is_shared() -> None:
    declared = set(COMPOSE["volumes"])
    for name, service in SERVICES.items():
        for volume in service.get("volumes", []):
            source = volume.split(":")[0]
            assert source in declared, f"{name} mounts undeclared volume {source}"
    # Uploaded videos written by the API must be readable by every worker.
    assert "vmdata:/data" in SERVICES["api"]["volumes"]
    assert "vmdata:/data" in SERVICES["worker"]["volumes"]


def test_dependencies_wait_for_healthy_services() -> None:
    for name in APP_SERVICES:
        depends = SERVICES[name]["depends_on"]
        assert set(depends) <= set(SERVICES)
        assert all(d["condition"] == "service_healthy" for d in depends.values())
