"""docker-compose.yml, checked without a Docker engine: its services, their commands and the settings
they pass are those the code understands."""

from __future__ import annotations

from pathlib import Path

import yaml

from app.core.config import Settings
from tethernet.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]


def compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def test_services_and_their_order():
    services = compose()["services"]
    assert set(services) == {"postgres", "redis", "migrate", "api", "worker"}
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    for name in ("api", "worker"):
        assert services[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
        assert services[name]["depends_on"]["redis"]["condition"] == "service_healthy"
    # The worker must be scalable: no fixed container name or host port.
    assert "container_name" not in services["worker"] and "ports" not in services["worker"]
    assert services["migrate"]["build"] == "." and (ROOT / "Dockerfile").exists()


def test_commands_parse_with_the_tethernet_cli():
    parser = build_parser()
    services = compose()["services"]
    for name in ("migrate", "api", "worker"):
        command = services[name]["command"]
        assert command[0] == "tethernet"
        args = parser.parse_args(command[1:])
        assert callable(args.handler)
    assert services["migrate"]["command"][1:] == ["db", "upgrade"]


def test_environment_is_valid_settings_for_postgres_and_redis():
    services = compose()["services"]
    postgres_env = services["postgres"]["environment"]
    for name in ("migrate", "api", "worker"):
        env = services[name]["environment"]
        assert all(key.startswith("TETHERNET_") for key in env)
        settings = Settings(**{key.removeprefix("TETHERNET_").lower(): value for key, value in env.items()})
        assert settings.resolved_database_url.startswith("postgresql+psycopg://")
        assert settings.resolved_broker_url.startswith("redis://redis:")
        assert not settings.embedded
        user_password = f"{postgres_env['POSTGRES_USER']}:{postgres_env['POSTGRES_PASSWORD']}@postgres"
        assert user_password in settings.resolved_database_url
        assert settings.resolved_database_url.endswith("/" + postgres_env["POSTGRES_DB"])


def test_the_api_requires_keys_and_takes_its_admin_key_from_the_environment():
    env = compose()["services"]["api"]["environment"]
    settings = Settings(**{key.removeprefix("TETHERNET_").lower(): value for key, value in env.items()})
    assert settings.auth == "required"
    assert env["TETHERNET_ADMIN_KEY"].startswith("${TETHERNET_ADMIN_KEY:?")  # compose refuses to start without it


def test_redis_persists_and_services_restart():
    """Redis loses accepted jobs' messages on a restart without persistence (the reconciler resends
    them, after a delay): compose keeps them on a volume with append-only persistence."""
    spec = compose()
    redis = spec["services"]["redis"]
    command = redis["command"]
    assert command[command.index("--appendonly") + 1] == "yes"
    data_dir = command[command.index("--dir") + 1]
    volume = next(v for v in redis["volumes"] if v.endswith(":" + data_dir))
    assert volume.split(":")[0] in spec["volumes"]
    for name in ("postgres", "redis", "api", "worker"):
        assert spec["services"][name]["restart"] in ("always", "unless-stopped", "on-failure"), name


def test_the_worker_healthcheck_is_a_tethernet_command():
    check = compose()["services"]["worker"]["healthcheck"]
    test = check["test"]
    assert test[0] == "CMD" and test[1] == "tethernet"
    args = build_parser().parse_args(test[2:])
    assert args.healthcheck and callable(args.handler)


def test_the_api_healthcheck_asks_for_the_apis_own_readiness():
    """The API container's health is its readiness (database and broker), not the workers': with /v1/health
    a stopped worker fleet and a queued job marked a working API unhealthy."""
    from app.api.main import create_app

    check = compose()["services"]["api"]["healthcheck"]["test"]
    url = next(part for part in check if "http://" in part)
    path = url.split("http://127.0.0.1:8000", 1)[1].split("'", 1)[0]
    assert path == "/v1/health/ready"
    assert path in create_app().openapi()["paths"]
