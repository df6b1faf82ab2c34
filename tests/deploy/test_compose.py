"""The Docker files say what the README promises. There is no Docker engine here, so the
compose file is read with PyYAML and the Dockerfile with a small instruction parser."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from backend.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
# read by scripts/run-production.sh and the image's command, not by Settings
SERVER_VARIABLES = {"STUDY_WEB_WORKERS", "STUDY_HOST", "STUDY_PORT", "STUDY_FORWARDED_ALLOW_IPS"}
# internal names a lab never needs to change
NOT_FOR_IT = {"STUDY_COOKIE_NAME", "STUDY_ADMIN_COOKIE_NAME", "STUDY_ECHO_SQL"}


def parse_dockerfile(text: str) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs: comments dropped, backslash continuations joined."""
    instructions: list[tuple[str, str]] = []
    pending = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if pending and line.startswith("#"):  # a comment inside a continued instruction
            continue
        if line.endswith("\\"):
            pending += line[:-1].rstrip() + " "
            continue
        full = (pending + line).strip()
        pending = ""
        keyword, _, arguments = full.partition(" ")
        instructions.append((keyword.upper(), arguments.strip()))
    if pending:
        raise ValueError(f"the Dockerfile ends inside a continued line: {pending!r}")
    return instructions


def exec_form(arguments: str) -> list[str]:
    value = json.loads(arguments)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value), arguments
    return value


def test_the_dockerfile_parser_reads_continuations_and_comments() -> None:
    parsed = parse_dockerfile("# c\nFROM a\nRUN x \\\n    # inner\n    && y\nCMD [\"b\"]\n")
    assert parsed == [("FROM", "a"), ("RUN", "x && y"), ("CMD", '["b"]')]
    with pytest.raises(ValueError, match="continued"):
        parse_dockerfile("RUN a \\\n")


@pytest.fixture(scope="module")
def dockerfile() -> list[tuple[str, str]]:
    return parse_dockerfile((ROOT / "Dockerfile").read_text())


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    loaded = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    assert isinstance(loaded, dict)
    return loaded


def deployment_section() -> str:
    readme = (ROOT / "README.md").read_text()
    match = re.search(r"^## Deployment\n(.*?)(?=^## |\Z)", readme, re.S | re.M)
    assert match, "README.md has no '## Deployment' section"
    return match.group(1)


def env_example_names() -> list[str]:
    names = []
    for line in (ROOT / ".env.example").read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            name, equals, _ = line.partition("=")
            assert equals, f".env.example: not NAME=value: {line!r}"
            names.append(name.strip())
    return names


def test_the_image_is_slim_python_and_runs_as_a_non_root_user(
        dockerfile: list[tuple[str, str]]) -> None:
    base = [args for keyword, args in dockerfile if keyword == "FROM"]
    assert len(base) == 1 and re.fullmatch(r"python:3\.1[1-9]-slim(-\w+)?", base[0]), base
    users = [args for keyword, args in dockerfile if keyword == "USER"]
    assert users and users[-1] not in ("root", "0"), users
    keywords = [keyword for keyword, _ in dockerfile]
    # the user switch comes after every build step, so nothing of the server runs as root
    assert max(i for i, k in enumerate(keywords) if k == "RUN") < keywords.index("USER")
    assert "useradd" in " ".join(args for keyword, args in dockerfile if keyword == "RUN")


def test_the_image_starts_the_production_server(dockerfile: list[tuple[str, str]]) -> None:
    commands = [args for keyword, args in dockerfile if keyword == "CMD"]
    assert len(commands) == 1
    command = " ".join(exec_form(commands[0]))
    assert "exec python -m backend serve" in command
    assert "--host 0.0.0.0" in command and "--port 8000" in command
    assert "--workers" in command and "STUDY_WEB_WORKERS" in command
    assert "--forwarded-allow-ips" in command and "STUDY_FORWARDED_ALLOW_IPS" in command
    assert ("EXPOSE", "8000") in dockerfile
    copied = " ".join(args for keyword, args in dockerfile if keyword == "COPY")
    for needed in ("backend", "migrations", "study_config", "maps", "frontend", "alembic.ini"):
        assert needed in copied, f"the image lacks {needed}"


def test_compose_has_the_app_the_database_and_a_one_shot_migration(
        compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert set(services) == {"app", "db", "migrate", "redis", "decisions"}
    db = services["db"]
    assert db["image"].startswith("postgres:")
    assert db["healthcheck"]["test"][:2] == ["CMD", "pg_isready"]
    volume, _, mount = db["volumes"][0].partition(":")
    assert mount == "/var/lib/postgresql/data"
    assert volume in compose["volumes"], "the database volume must be a named volume"

    migrate = services["migrate"]
    assert migrate["command"][-3:] == ["alembic.ini", "upgrade", "head"]
    assert "alembic" in migrate["command"]
    assert migrate["restart"] == "no"
    assert migrate["depends_on"]["db"]["condition"] == "service_healthy"


def test_the_app_waits_for_the_migration_and_a_healthy_database(
        compose: dict[str, Any]) -> None:
    app = compose["services"]["app"]
    assert app["depends_on"] == {"db": {"condition": "service_healthy"},
                                 "migrate": {"condition": "service_completed_successfully"},
                                 "redis": {"condition": "service_healthy"}}
    assert app["ports"] == ["127.0.0.1:${STUDY_PORT:-8000}:8000"]
    assert app["env_file"] == ".env"
    assert app["environment"]["STUDY_ENVIRONMENT"] == "production"
    assert "/health" in " ".join(app["healthcheck"]["test"])
    # the app and the migration talk to the same database, the db service
    url = app["environment"]["STUDY_DATABASE_URL"]
    assert url == compose["services"]["migrate"]["environment"]["STUDY_DATABASE_URL"]
    assert url.startswith("postgresql+psycopg://study:") and url.endswith("@db:5432/study")


def test_every_setting_in_the_readme_is_in_env_example_and_back() -> None:
    in_readme = set(re.findall(r"STUDY_[A-Z_]+[A-Z]", deployment_section()))
    in_example = {name for name in env_example_names() if name.startswith("STUDY_")}
    assert in_readme - in_example == set(), "named in the README, missing in .env.example"
    assert in_example - in_readme == set(), "in .env.example, not named in the README"


def test_env_example_names_real_settings_and_all_that_a_lab_needs() -> None:
    names = env_example_names()
    assert len(names) == len(set(names)), "a name appears twice in .env.example"
    fields = {f"STUDY_{name.upper()}" for name in Settings.model_fields}
    study_names = {name for name in names if name.startswith("STUDY_")}
    assert study_names - fields - SERVER_VARIABLES == set(), "not a setting (typo?)"
    assert fields - NOT_FOR_IT - study_names == set(), "settings missing from .env.example"
    script = (ROOT / "scripts" / "run-production.sh").read_text()
    for name in SERVER_VARIABLES:
        assert name in script


def test_the_dockerignore_keeps_secrets_and_local_data_out() -> None:
    ignored = (ROOT / ".dockerignore").read_text().split()
    for pattern in (".env", ".git", ".venv", "data"):
        assert pattern in ignored


def test_decisions_run_on_a_scalable_service_through_the_broker(
        compose: dict[str, Any]) -> None:
    services = compose["services"]
    app, decisions, redis = services["app"], services["decisions"], services["redis"]
    assert app["environment"]["STUDY_DECISION_ENGINE"] == "celery"
    broker = app["environment"]["STUDY_CELERY_BROKER_URL"]
    assert broker == decisions["environment"]["STUDY_CELERY_BROKER_URL"] == \
        "redis://redis:6379/0"
    assert decisions["command"] == ["python", "-m", "backend", "decision-worker"]
    assert decisions["image"] == app["image"]  # the same code decides as serves
    assert "ports" not in decisions and "container_name" not in decisions  # so it can scale
    assert redis["image"].startswith("redis:") and "--save" in redis["command"]
