"""The ``/verify`` group of a result file: the report of ``hybridstab verify``
(:mod:`hybridstab.workflows.verify`) as JSON in its attribute ``report``, and its headline
values as attributes of their own."""

from __future__ import annotations

import json
from pathlib import Path

from .atomic import atomic_hdf5
from .stored import StoredResultError, open_hdf5

#: report keys also stored as attributes of ``/verify``
HEADLINE_KEYS = ("dt", "dt_factor", "verified_dt", "max_flip", "passed", "verdict_on", "seed")

#: the longest stored report that is read (a larger one is not a report verify wrote)
MAX_REPORT_CHARS = 1 << 20


def write_verification(path: str | Path, report: dict) -> Path:
    """Write ``report`` (a JSON-ready dict with the :data:`HEADLINE_KEYS`) into the result file
    ``path`` as the group ``/verify``, replacing an older one: the file is copied into memory,
    changed there and written back under a temporary name, then renamed into place
    (:func:`~hybridstab.io.atomic.atomic_hdf5`), never edited in place."""
    path = Path(path)
    with atomic_hdf5(path, force=True, edit=True) as f:
        if "verify" in f:
            del f["verify"]
        g = f.create_group("verify")
        g.attrs["report"] = json.dumps(report)
        for key in HEADLINE_KEYS:
            g.attrs[key] = report[key]
    return path


def read_verification(path: str | Path) -> dict | None:
    """The stored ``/verify`` report of a result file, or None (StoredResultError when the
    group is there but holds no readable report)."""
    with open_hdf5(path) as f:
        if "verify" not in f:
            return None
        text = f["verify"].attrs.get("report")
    try:
        report = json.loads(text) if isinstance(text, str) and len(text) <= MAX_REPORT_CHARS else None
    except ValueError:
        report = None
    if not isinstance(report, dict) or not isinstance(report.get("groups"), dict):
        raise StoredResultError(f"{path}: its /verify group holds no readable verification report.")
    return report
