"""``vesselmotion users``: the first admin (no default password), listing, password resets.
On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import timedelta

import pytest
from argon2 import PasswordHasher
from auth_support import fast_argon2  # noqa: F401
from click.testing import CliRunner
from fastapi.testclient import TestClient

from vesselmotion.api.app import create_app
from vesselmotion.cli import main
from vesselmotion.db.base import utcnow
from vesselmotion.db.repositories import users as user_repo
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.settings import load_settings

PASSWORD = "quay wall fender"


@pytest.fixture
def cli_env(clean_env, migrated_url, fast_argon2, monkeypatch):  # noqa: ANN001, ANN201, F811
    """The CLI's settings point at the migrated database; yields a session factory on it."""
    monkeypatch.setenv("VM_DATA_DIR", str(clean_env / "data"))
    monkeypatch.setenv("VM_DATABASE_URL", migrated_url)
    engine = make_engine(migrated_url)
    yield session_factory(engine)
    engine.dispose()


def _run(args: list[str], stdin: str | None = None):  # noqa: ANN202
    return CliRunner().invoke(main, args, input=stdin)


def _users(sessions) -> list:  # noqa: ANN001
    with session_scope(sessions) as session:
        return user_repo.list_users(session)


def test_there_is_no_user_until_the_first_admin_is_created(cli_env) -> None:  # noqa: ANN001
    assert _users(cli_env) == []
    listed = _run(["users", "list"])
    assert listed.exit_code == 0 and "no users" in listed.output
    made = _run(["users", "create-admin", "Ops@Port.example", "--password-stdin"],
                stdin=PASSWORD + "\n")
    assert made.exit_code == 0, made.output
    assert "admin ops@port.example created (id 1)" in made.output
    [user] = _users(cli_env)
    assert (user.email, user.role, user.active) == ("ops@port.example", "admin", True)
    assert user.password_hash.startswith("$argon2id$")
    assert PasswordHasher().verify(user.password_hash, PASSWORD)
    assert PASSWORD not in made.output
    listed = _run(["users", "list"]).output.splitlines()
    assert listed[0].split() == ["id", "email", "role", "active", "created"]
    assert listed[1].split()[:4] == ["1", "ops@port.example", "admin", "yes"]


def test_the_new_admin_can_sign_in_through_the_api(cli_env, clean_env) -> None:  # noqa: ANN001
    assert _run(["users", "create-admin", "ops@port.example", "--password-stdin"],
                stdin=PASSWORD + "\n").exit_code == 0
    app = create_app(load_settings(env_file=None))
    with TestClient(app) as client:
        answer = client.post("/api/v1/auth/login",
                             json={"email": "ops@port.example", "password": PASSWORD})
    assert answer.status_code == 200 and answer.json()["role"] == "admin"


def test_the_password_is_prompted_twice(cli_env) -> None:  # noqa: ANN001
    made = _run(["users", "create-admin", "ops@port.example"],
                stdin=f"{PASSWORD}\n{PASSWORD}\n")
    assert made.exit_code == 0, made.output
    assert made.output.count("Password") == 1 and "Repeat for confirmation" in made.output
    assert PasswordHasher().verify(_users(cli_env)[0].password_hash, PASSWORD)
    mismatch = _run(["users", "create-admin", "two@port.example"],
                    stdin=f"{PASSWORD}\n{PASSWORD}x\n")
    assert mismatch.exit_code != 0 and "do not match" in mismatch.output
    assert len(_users(cli_env)) == 1


@pytest.mark.parametrize(("args", "stdin", "words"), [
    (["ops@port.example"], "short pass\n", "has 10 characters; use at least 12"),
    (["ops@port.example"], "\n", "has 0 characters"),
    (["not-an-address"], PASSWORD + "\n", "is not an e-mail address"),
])
def test_a_weak_password_or_bad_address_is_refused(cli_env, args, stdin, words) -> None:  # noqa: ANN001
    refused = _run(["users", "create-admin", *args, "--password-stdin"], stdin=stdin)
    assert refused.exit_code == 2
    assert words in refused.output and refused.output.startswith("error: ")
    assert _users(cli_env) == []


def test_an_existing_address_is_not_overwritten(cli_env) -> None:  # noqa: ANN001
    args = ["users", "create-admin", "ops@port.example", "--password-stdin"]
    assert _run(args, stdin=PASSWORD + "\n").exit_code == 0
    again = _run(args, stdin="another long password\n")
    assert again.exit_code == 2 and "exists already" in again.output
    assert PasswordHasher().verify(_users(cli_env)[0].password_hash, PASSWORD)


def test_reset_password_replaces_the_hash_and_logs_out_sessions(cli_env) -> None:  # noqa: ANN001
    with session_scope(cli_env) as session:
        user = user_repo.create_user(session, "op@port.example", "!none", role="operator")
        user_repo.create_session(session, user.id, "a" * 64, utcnow() + timedelta(hours=1))
    reset = _run(["users", "reset-password", "OP@port.example", "--password-stdin"],
                 stdin="a fresh long password\n")
    assert reset.exit_code == 0, reset.output
    assert "1 session(s) logged out" in reset.output
    with session_scope(cli_env) as session:
        assert user_repo.find_session(session, "a" * 64, utcnow()) is None
        stored = user_repo.get_user_by_email(session, "op@port.example").password_hash
    assert PasswordHasher().verify(stored, "a fresh long password")
    unknown = _run(["users", "reset-password", "who@port.example", "--password-stdin"],
                   stdin="a fresh long password\n")
    assert unknown.exit_code == 2 and "no user who@port.example" in unknown.output


def test_an_unmigrated_database_is_reported(clean_env, monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.setenv("VM_DATA_DIR", str(clean_env / "data"))
    refused = _run(["users", "list"])
    assert refused.exit_code == 2
    assert refused.output.strip() == "error: database: not migrated: run `vesselmotion db upgrade`"
