"""The ``execution:`` block of a config, and the ``--scheduler`` / ``--cluster`` flags.

It says where the tiles run, never what they compute: it is kept out of the experiment (and so of
``config_sha256``), and a run on a cluster writes exactly the results of a local run.
"""

from __future__ import annotations

import os
import re

from pydantic import (BaseModel, ConfigDict, Field, StrictFloat, StrictInt, ValidationError, field_validator,
                      model_validator)

from ..errors import ConfigError

#: ``local`` or ``local:N``: a LocalCluster of N worker processes (default: one per core)
LOCAL_CLUSTER = re.compile(r"^local(?::([1-9][0-9]{0,3}))?$")
#: the most worker processes of a local cluster per core of this machine (each worker integrates
#: on one thread: more only share the cores and multiply the memory and start-up time)
LOCAL_WORKERS_PER_CORE = 4
#: environment variable that sets another most local workers (a whole number)
MAX_LOCAL_WORKERS_ENV = "HYBRIDSTAB_MAX_LOCAL_WORKERS"


#: the transports a dask client reaches a scheduler by (an address without one is tcp)
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def scheduler_address_problem(address: str) -> str | None:
    """What is wrong with the form of a scheduler address (None when it reads as
    SCHEME://HOST:PORT with a known scheme, or HOST:PORT)."""
    from urllib.parse import urlsplit

    full = address if "://" in address else f"tcp://{address}"
    try:
        parts = urlsplit(full)
        port = parts.port
    except ValueError as exc:
        return str(exc)
    if parts.scheme not in SCHEDULER_SCHEMES:
        return f"unknown scheme {parts.scheme[:20]!r}"
    if not parts.hostname:
        return "no host"
    if not port:
        return "no port" if port is None else "port 0"
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username is not None:
        return "more than a host and a port"
    return None


def max_local_workers() -> int:
    """The most worker processes ``cluster: local:N`` may start: :data:`LOCAL_WORKERS_PER_CORE`
    per core, or the value of :data:`MAX_LOCAL_WORKERS_ENV` (ValueError when that is not a
    positive whole number)."""
    raw = os.environ.get(MAX_LOCAL_WORKERS_ENV)
    if raw is None or not raw.strip():
        return LOCAL_WORKERS_PER_CORE * (os.cpu_count() or 1)
    if not raw.strip().isdigit() or int(raw) < 1:
        raise ValueError(f"the environment variable {MAX_LOCAL_WORKERS_ENV} must be a positive whole number "
                         f"(the most local workers), got {raw[:20]!r}")
    return int(raw)


class ExecutionOptions(BaseModel):
    """``scheduler``: the address of a running dask scheduler (``tcp://HOST:8786``); ``cluster``:
    ``local[:N]``, a LocalCluster of N single-threaded worker processes started for the run;
    neither: this process. ``connect_timeout``: seconds to wait for the scheduler to answer."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scheduler: str | None = Field(default=None, min_length=1, max_length=200)
    cluster: str | None = None
    connect_timeout: StrictInt | StrictFloat = Field(default=10.0, gt=0, le=3600)   # no booleans

    @field_validator("scheduler")
    @classmethod
    def _address(cls, value: str | None) -> str | None:
        if value is None:
            return value
        problem = ("an option" if value.startswith("-") else "spaces" if any(c.isspace() for c in value)
                   else scheduler_address_problem(value))
        if problem is not None:
            raise ValueError(f"expected a scheduler address SCHEME://HOST:PORT (SCHEME one of "
                             f"{', '.join(SCHEDULER_SCHEMES)}), such as tcp://127.0.0.1:8786; got {value[:80]!r} "
                             f"({problem})")
        return value

    @field_validator("cluster")
    @classmethod
    def _cluster(cls, value: str | None) -> str | None:
        match = LOCAL_CLUSTER.match(value) if value is not None else None
        if value is not None and match is None:
            raise ValueError("expected local or local:N (N worker processes, 1 to 9999)")
        if match is not None and match.group(1) and int(match.group(1)) > max_local_workers():
            cores = os.cpu_count() or 1
            raise ValueError(f"{value} asks for {match.group(1)} worker processes, more than the {max_local_workers()} "
                             f"a local cluster may start here ({LOCAL_WORKERS_PER_CORE} per core, {cores} "
                             f"core{'s' if cores != 1 else ''}; set the environment variable "
                             f"{MAX_LOCAL_WORKERS_ENV} to allow more)")
        return value

    @model_validator(mode="after")
    def _one_place(self) -> "ExecutionOptions":
        if self.scheduler is not None and self.cluster is not None:
            raise ValueError("give scheduler or cluster, not both")
        return self

    @property
    def distributed(self) -> bool:
        return self.scheduler is not None or self.cluster is not None

    @property
    def local_workers(self) -> int:
        """Worker processes of ``cluster: local[:N]``."""
        match = LOCAL_CLUSTER.match(self.cluster or "")
        if match is None:
            raise ValueError("not a local cluster")
        return int(match.group(1)) if match.group(1) else (os.cpu_count() or 1)

    def overridden(self, scheduler: str | None = None, cluster: str | None = None) -> "ExecutionOptions":
        """These options with the command line's ``--scheduler`` / ``--cluster`` (the flag wins)."""
        if scheduler is None and cluster is None:
            return self
        return ExecutionOptions(scheduler=scheduler, cluster=cluster, connect_timeout=self.connect_timeout)


def execution_for(block: ExecutionOptions | None, scheduler: str | None = None,
                  cluster: str | None = None) -> ExecutionOptions:
    """Where to run: a config's ``execution:`` block with the ``--scheduler`` / ``--cluster``
    flags over it (a flag wins); a bad flag is a ConfigError naming it."""
    base = block or ExecutionOptions()
    try:
        return base.overridden(scheduler, cluster)
    except ValidationError as err:
        e = err.errors()[0]
        field = e["loc"][0] if e["loc"] else ("scheduler" if scheduler is not None else "cluster")
        flag = f"--{field}" if field in ("scheduler", "cluster") else "--scheduler / --cluster"
        raise ConfigError(f"{flag}: {e['msg'].removeprefix('Value error, ')}.") from None
