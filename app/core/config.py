"""Service settings, read from environment variables prefixed ``TETHERNET_`` (pydantic-settings).

Embedded mode (the default) needs none of them: the database is a SQLite file and the Celery broker is
kombu's SQLAlchemy transport on a second SQLite file, both in ``TETHERNET_DATA_DIR``. Distributed mode sets
``TETHERNET_DATABASE_URL=postgresql+psycopg://...`` and ``TETHERNET_BROKER_URL=redis://...``; nothing
else changes.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from sim import limits as sim_limits
from sim.campaign import designs as sim_campaign_limits
from sim.cores import usable_cores
from sim.errors import validation_message
from sim.field_range import BOUND_ERRORS, allowed_range


class Settings(BaseSettings):
    """Every knob of the service. Field names are the environment variables without the prefix."""

    model_config = SettingsConfigDict(env_prefix="TETHERNET_", extra="ignore")

    data_dir: Path = Field(Path("data"), description="Directory of the embedded SQLite files")
    database_url: str | None = Field(
        None,
        description="SQLAlchemy URL of the results database; default sqlite:///DATA_DIR/tethernet.sqlite",
    )
    broker_url: str | None = Field(None, description="Celery broker URL; default sqla+sqlite:///DATA_DIR/broker.sqlite")
    queue: str = Field("tethernet", min_length=1, max_length=200, description="Celery queue of simulation jobs")
    # Celery's own default too. With 1, `make run` ran a campaign on one core where `tethernet campaign` took
    # them all: the capture study's 128-member version took 707 s through the service on 1 process, 305 s on 2.
    worker_concurrency: int = Field(
        default_factory=lambda: min(64, usable_cores()), ge=1, le=64,
        description="Worker processes per `tethernet worker`; default: the cores this process may use (at most 64)",
    )

    # Jobs: time limits, leases, retries.
    task_soft_time_limit: float = Field(
        600.0, gt=0, description="Wall time after which a run is stopped and marked failed [s]"
    )
    task_time_limit: float = Field(
        660.0, gt=0, description="Wall time after which the worker process running a job is killed [s]"
    )
    lease_seconds: float = Field(
        30.0, gt=0, description="A running job whose heartbeat is older than this is taken as lost [s]"
    )
    sweep_interval: float = Field(
        10.0, gt=0, description="How often each worker looks for lost running jobs to run again [s]"
    )
    max_attempts: int = Field(3, ge=1, le=100, description="Runs of one job before it is marked failed [-]")
    resend_delay: float = Field(
        15.0,
        gt=0,
        description="A queued job that no worker holds and whose message is no longer in the broker is sent "
        "again after this (also the outbox's delay for a job its API never sent) [s]",
    )
    database_timeout: float = Field(
        5.0,
        gt=0,
        le=300,
        description="Longest wait for the database: connect, each statement, SQLite's busy lock [s]",
    )
    broker_timeout: float = Field(
        3.0, gt=0, le=300, description="Longest wait for the broker: connect and each socket read or write [s]"
    )
    broker_polling_interval: float = Field(
        0.1, gt=0, le=10, description="Embedded broker: how often an idle worker looks for new jobs [s]"
    )
    broker_visibility_timeout: float = Field(
        3600.0, gt=0, description="Redis: an unacknowledged job is redelivered after this [s]"
    )

    # Work limits per request (tighter than the library's own, sim/limits.py).
    max_knots_per_side: int = Field(
        31, ge=2, le=sim_limits.MAX_KNOTS_PER_SIDE, description="Largest net N (N x N knots) [-]"
    )
    max_segments_per_cable: int = Field(
        4, ge=1, le=sim_limits.MAX_SEGMENTS_PER_CABLE, description="Finest mass-spring refinement [-]"
    )
    max_t_end: float = Field(30.0, gt=0, le=sim_limits.MAX_T_END, description="Longest simulated time [s]")
    max_run_core_seconds: float = Field(
        300.0,
        gt=0,
        le=sim_limits.MAX_CORE_SECONDS,
        description="Most estimated work of one run up to t_end, in core-seconds of the engine's measured cost [s]",
    )
    max_snapshots: int = Field(200, ge=0, le=sim_limits.MAX_SNAPSHOTS, description="Most stored snapshots [-]")
    max_samples: int = Field(
        100_000,
        ge=10,
        description="Most time-series samples of one run (numerics.t_end / numerics.output_interval + 1) [-]",
    )
    max_output_bytes: int = Field(
        50_000_000,
        ge=100_000,
        description="Most bytes of time series and snapshots one run may store, before compression [bytes]",
    )
    max_campaign_members: int = Field(
        10_000, ge=1, le=sim_campaign_limits.MAX_CAMPAIGN_MEMBERS, description="Most members of one campaign [-]"
    )
    max_campaign_node_steps: float = Field(
        5.0e10,
        gt=0,
        le=sim_campaign_limits.MAX_CAMPAIGN_NODE_STEPS,
        description="Most total work of one campaign, the sum of its members' node-steps [-]",
    )
    campaign_chunk_size: int = Field(
        0,
        ge=0,
        le=1000,
        description="Members per worker task of a campaign; 0: automatic (about 4 per worker process, rounded up "
        "to a multiple of 8 (the SIMD lanes' width, off by default), at most 48) [-]",
    )
    max_request_bytes: int = Field(1_000_000, ge=1024, description="Largest request body [bytes]")
    max_page_size: int = Field(500, ge=1, le=10_000, description="Largest `limit` of a list request [-]")
    api_threads: int = Field(
        8,
        ge=1,
        le=256,
        description="Threads per API process for the routes that wait on the database; beyond a few they add "
        "only contention for Python's interpreter lock, below a few a slow request (an export) holds up the "
        "others (bench/api_load.py) [-]",
    )
    allowed_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: ["localhost", "127.0.0.1"],
        min_length=1,
        description="Host names the API answers to (the request's Host header), comma-separated; "
        "'*.example.org' for its subdomains, '*' for any; other hosts get 400",
    )

    @field_validator("allowed_hosts", mode="before")
    @classmethod
    def _comma_separated(cls, value: Any) -> Any:
        if isinstance(value, str):
            return [host.strip() for host in value.split(",") if host.strip()]
        return value

    # Access control (app/api/auth.py).
    auth: Literal["auto", "required", "open"] = Field(
        "auto",
        description="API keys: required (every /v1 call but health and materials needs one), open (no access "
        "control) or auto (open while no key exists, required once one does)",
    )
    key_cache_seconds: float = Field(
        0.0,
        ge=0,
        le=60,
        description="How long an API process trusts an API key it has looked up before it looks it up again; 0: on "
        "every call, so that a revoked key is refused at once by every process. Above 0, a key revoked through "
        "another API process or `tethernet keys revoke` is still accepted for up to this long (through this "
        "process: refused at once); it saves a database read per call with a key [s]",
    )
    allow_open: bool = Field(
        False, description="Let `tethernet serve` listen on an address other than loopback without keys"
    )
    admin_key: SecretStr | None = Field(
        None,
        min_length=20,
        description="An admin API key (team admin) accepted besides those in the database, e.g. for "
        "docker-compose; compared by hash",
    )

    @model_validator(mode="after")
    def _hard_limit_after_soft(self) -> Settings:
        if self.task_time_limit <= self.task_soft_time_limit:
            raise ValueError("task_time_limit must be larger than task_soft_time_limit")
        return self

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return _file_url("sqlite", self.data_dir, "tethernet.sqlite")

    @property
    def resolved_broker_url(self) -> str:
        if self.broker_url:
            return self.broker_url
        return _file_url("sqla+sqlite", self.data_dir, "broker.sqlite")

    @property
    def embedded(self) -> bool:
        """True when the database is a SQLite file (the default)."""
        return self.resolved_database_url.startswith("sqlite")

    def ensure_data_dir(self) -> None:
        """Create the data directory when an embedded file lives there."""
        if self.resolved_database_url.startswith("sqlite") or self.resolved_broker_url.startswith("sqla+sqlite"):
            self.data_dir.mkdir(parents=True, exist_ok=True)


def _file_url(scheme: str, data_dir: Path, name: str) -> str:
    """The URL of the file ``name`` in ``data_dir``, its path made absolute (a relative data directory is the
    working directory's)."""
    return _resolved_url(scheme, data_dir, name, "" if data_dir.is_absolute() else os.getcwd())


@lru_cache(maxsize=64)
def _resolved_url(scheme: str, data_dir: Path, name: str, working_directory: str) -> str:
    # Resolved once: every request asks for the database's URL two to seven times (the key's check, the session,
    # the read on the event loop), and resolving a path is a system call per component: 17 -> 2 us per call in
    # process. The GET of one run on the embedded default (one API process, h2load with 6 connections, 10,000
    # requests, 5 rounds alternating, twenty-fifth session): 0.66 -> 0.53 ms of the API's CPU (medians, 0.80x).
    return f"{scheme}:///{(data_dir / name).resolve()}"


def describe_invalid(error: ValidationError) -> str:
    """The invalid settings of ``error`` (``Settings()`` refused the environment), one line each, named by
    the environment variable, with the allowed range of a crossed bound; the values themselves are not shown
    (a key is a secret)."""
    prefix = Settings.model_config["env_prefix"]
    lines = []
    for item in error.errors():
        name = prefix + str(item["loc"][0]).upper() if item["loc"] else "settings"
        message = validation_message(item)
        if item["type"] in ("too_short", "string_too_short"):
            message = f"should have at least {item['ctx']['min_length']} characters"
        elif item["type"] in ("too_long", "string_too_long"):
            message = f"should have at most {item['ctx']['max_length']} characters"
        elif item["type"] in BOUND_ERRORS and (span := allowed_range(Settings, item["loc"])) is not None:
            message = f"{message}; allowed: {span}"
        lines.append(f"{name}: {message}")
    return "\n".join(lines)


@lru_cache
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    settings = Settings()
    settings.ensure_data_dir()
    return settings
