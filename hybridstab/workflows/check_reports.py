"""What ``hybridstab check`` leaves for a CI system: a JUnit XML report and the figures of failing entries.

The JUnit report has one test case per baselines entry (``classname`` ``hybridstab.check``, the
entry's label as name, its wall time); a drifting entry carries a ``<failure>`` whose message names
each count outside its tolerance with the measured and the expected count, and whose text lists
every outcome. CI systems (GitHub Actions reporters, GitLab's ``artifacts:reports:junit``, Jenkins)
show such entries like failing tests. Both files are written atomically (:mod:`hybridstab.io.atomic`).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Mapping, Sequence

from ..io.atomic import atomic_write_text
from .baselines import Comparison, Measured

#: the ``classname`` of every test case of the report
CLASSNAME = "hybridstab.check"


def comparison_text(c: Comparison) -> str:
    """``captured 120 vs expected 145 (-25, allowed ±0.0)``."""
    return f"{c.outcome} {c.got} vs expected {c.expected} ({c.delta:+d}, allowed ±{c.allowed:.1f})"


def size_change_text(m: Measured) -> str | None:
    """What changed about the entry's number of points (None when it did not)."""
    if m.entry.n_points is None or m.entry.n_points == m.n_points:
        return None
    return (f"grid has {m.n_points} points, the baseline {m.entry.n_points} (resolution or config grid "
            "changed)")


def drift_texts(m: Measured) -> list[str]:
    """One text per way ``m`` fails its baseline: a changed number of points, then each count
    outside its tolerance, as ``captured: measured 120, expected 145 (-25, allowed ±0.0)`` (empty
    when the entry passes)."""
    size = size_change_text(m)
    return ([size] if size else []) + [f"{c.outcome}: measured {c.got}, expected {c.expected} ({c.delta:+d}, "
                                       f"allowed ±{c.allowed:.1f})" for c in m.comparisons if not c.ok]


def counts_table(m: Measured) -> str:
    """Every outcome's measured and expected count, one line each."""
    rows = [f"{m.label}: {m.n_points} points (baseline {m.entry.n_points})"]
    rows += [f"  {'ok   ' if c.ok else 'DRIFT'} {c.outcome:<9} measured {c.got:>7d}  expected {c.expected:>7d}  "
             f"({c.delta:+d}, allowed ±{c.allowed:.1f})" for c in m.comparisons]
    return "\n".join(rows)


def junit_xml(measured: Sequence[Measured], suite: str, figures: Mapping[int, Path] | None = None) -> str:
    """The JUnit XML report of ``measured`` (the test suite named ``suite``, e.g. the baselines
    file); ``figures`` maps an index of ``measured`` to the figure written for that entry."""
    figures = figures or {}
    failed = [i for i, m in enumerate(measured) if drift_texts(m)]
    total = f"{sum(m.wall_seconds for m in measured):.3f}"
    counts = {"tests": str(len(measured)), "failures": str(len(failed)), "errors": "0", "skipped": "0",
              "time": total}
    root = ET.Element("testsuites", {"name": "hybridstab check", **counts})
    suite_el = ET.SubElement(root, "testsuite", {"name": suite, **counts})
    for i, m in enumerate(measured):
        case = ET.SubElement(suite_el, "testcase", {"classname": CLASSNAME, "name": m.label,
                                                    "time": f"{m.wall_seconds:.3f}"})
        table = counts_table(m)
        if i in figures:
            table += f"\nfigure: {figures[i]}"
        if i in failed:
            failure = ET.SubElement(case, "failure", {"type": "basin-size drift",
                                                      "message": "; ".join(drift_texts(m))})
            failure.text = table
        else:
            ET.SubElement(case, "system-out").text = table
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write_junit(path: str | Path, measured: Sequence[Measured], suite: str,
                figures: Mapping[int, Path] | None = None) -> Path:
    """Write :func:`junit_xml` to ``path`` atomically (its folder is created; a file there is replaced)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, junit_xml(measured, suite, figures))


def write_failure_figures(folder: str | Path, measured: Sequence[Measured]) -> dict[int, Path]:
    """The basin figure (or samples figure) of each failing entry of ``measured``, written as
    ``folder/<name>.png`` (``<name>_2.png``, ... for entries of the same name; a file there is
    replaced); returns index -> path. Entries measured without their result are skipped."""
    from ..plots.basin import plot_result

    folder = Path(folder)
    written: dict[int, Path] = {}
    used: set[str] = set()
    for i, m in enumerate(measured):
        if not drift_texts(m) or m.result is None:
            continue
        stem = _file_stem(m.name or f"entry_{i}")
        name, k = stem, 1
        while name in used:
            k += 1
            name = f"{stem}_{k}"
        used.add(name)
        folder.mkdir(parents=True, exist_ok=True)
        plot_result(folder / f"{name}.png", m.result)
        written[i] = folder / f"{name}.png"
    return written


def _file_stem(name: str) -> str:
    """``name`` with every run of characters outside letters, digits, ``_.-`` replaced by ``_``."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", name).strip(".") or "entry"
