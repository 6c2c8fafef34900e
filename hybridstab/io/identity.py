"""Which config, points and version a result or partial file was written from: the one reading
of its root attributes ``config_sha256``, ``points_sha256`` and ``hybridstab_version``, behind
every decision whether a stored file is kept, continued, extended or replaced."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


@dataclass(frozen=True)
class FileIdentity:
    """The config (``config_sha256``), the initial conditions (``points_sha256``: a sample's
    design and seed, the config's sha in files without one) and the hybridstab version of a file."""

    config_sha256: str
    points_sha256: str
    version: str

    def same_config(self, config_sha256: str, version: str) -> bool:
        """Whether the file was written from config ``config_sha256`` by ``version``."""
        return (self.config_sha256, self.version) == (config_sha256, version)

    def same_points(self, points_sha256: str, version: str) -> bool:
        """Whether the file holds the points ``points_sha256`` computed by ``version``."""
        return (self.points_sha256, self.version) == (points_sha256, version)


def identity_from_attrs(attrs: Mapping) -> FileIdentity:
    """The identity a file's root attributes ``attrs`` state (KeyError when one is missing)."""
    config = str(attrs["config_sha256"])
    return FileIdentity(config_sha256=config, points_sha256=str(attrs.get("points_sha256", config)),
                        version=str(attrs["hybridstab_version"]))
