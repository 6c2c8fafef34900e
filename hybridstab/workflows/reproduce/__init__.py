"""``hybridstab reproduce``: regenerate every number and figure of the reproduction of claims C1-C11.

:func:`reproduce` runs every claim (:mod:`.claims`, each through the library calls of the
``hybridstab`` commands it lists, :mod:`.steps`), writes the results, figures and
``reproduction.json`` (all measured numbers) into the output folder, and writes the report
(REPRODUCTION.md, :mod:`.report`) from that JSON document alone. The paper's printed values live
in :mod:`.paper`, labelled as the paper's; no other number of the report is typed by hand.

A full run also writes small copies of the report's figures (PNG, at most
:data:`~.figures.COPY_MAX_WIDTH` pixels wide, no time stamp) into ``docs/figures/`` beside the
report, which the report links: the results folder is not committed, the copies are. An unchanged
figure leaves its copy untouched.

``quick=True`` runs the same steps on tiny grids (the test suite's smoke run, seconds); its
report says so at the top, links the figures in the output folder and writes no copies.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from ... import __version__
from ...io.atomic import atomic_write_text
from .claims import CONFIGS, FULL_PLAN, QUICK_PLAN, VERDICTS, run_all
from .report import CLAIM_IDS, render_report, report_figures
from .steps import DEFAULT_OUT, Context, shell

__all__ = ["CLAIM_IDS", "VERDICTS", "default_report_path", "repo_root", "render_report", "reproduce"]

JSON_NAME = "reproduction.json"
SIDE_BY_SIDE = "basin_linear_vs_hybrid.png"
#: where a full run puts the committed copies of the report's figures, relative to the report's folder
FIGURE_COPIES = Path("docs") / "figures"


def repo_root() -> Path:
    """The folder holding ``configs/paper`` (the repository root of an editable install), else the cwd."""
    here = Path(__file__).resolve().parents[2]
    return here if (here / "configs" / "paper").is_dir() else Path.cwd()


def default_report_path(out: str | Path, quick: bool) -> Path:
    """``REPRODUCTION.md`` in the cwd (the repository root) for a full run; ``OUT/REPRODUCTION.md`` for
    ``--quick``, so a smoke run never replaces the real report."""
    return Path(out) / "REPRODUCTION.md" if quick else Path("REPRODUCTION.md")


def _git(root: Path) -> tuple[str | None, bool | None]:
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None, None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip(), bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, None


def _clean(obj):
    """JSON-ready copy: NaN/inf -> None, numpy scalars -> Python, tuples -> lists."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def reproduce(out: str | Path = DEFAULT_OUT, *, quick: bool = False, threads: int | None = None,
              report: str | Path | None = None, root: str | Path | None = None,
              log: Callable[[str], None] | None = None) -> dict:
    """Run the reproduction; write ``OUT/reproduction.json``, the figures and the report. Returns the document.

    ``report`` defaults to :func:`default_report_path`; ``root`` (where ``configs/`` is) to
    :func:`repo_root`; ``log`` receives one line per step.
    """
    from ...execution.backends import set_threads
    from ...plots.reproduction import plot_side_by_side
    from .figures import write_small_copies

    t0 = time.perf_counter()
    out = Path(out)
    root = Path(root) if root is not None else repo_root()
    report_path = Path(report) if report is not None else default_report_path(out, quick)
    plan = QUICK_PLAN if quick else FULL_PLAN
    n_threads = set_threads(threads)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(root=root, out=out, threads=threads, log=log or (lambda _m: None))
    claims, memory = run_all(ctx, plan)

    side = plot_side_by_side(out / SIDE_BY_SIDE,
                             [memory["linear_big"]["_result"], memory["literal_big"]["_result"],
                              memory["hybrid_big"]["_result"]],
                             ["linear controller alone", "hybrid, the paper's literal numbers",
                              "hybrid, working design"])
    figures = {
        "side_by_side": str(side),
        "fig1_normal_form": claims["C2"]["figures"][0],
        "fig4_hybrid": claims["C11"]["figures"][0],
        "fig4_literal": claims["C11"]["figures"][1],
        "barriers_only_trajectory": claims["C8"]["figures"][1],
    }
    command = ["hybridstab", "reproduce"]
    if out != DEFAULT_OUT:
        command += ["--out", str(out)]
    if quick:
        command.append("--quick")
    if report is not None:
        command += ["--report", str(report)]
    commit, dirty = _git(root)
    from ...config import load_experiment

    hyb = load_experiment(root / CONFIGS["hybrid"]).experiment
    meta = {
        "command": shell(command), "quick": quick, "hybridstab_version": __version__, "git_commit": commit,
        "git_dirty": dirty, "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "threads": n_threads, "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
        "out": str(out), "out_display": out.as_posix().rstrip("/"), "json": str(out / JSON_NAME),
        "report": str(report_path), "root": str(root),
        "conventions": {"capture_radius2": hyb.classify.capture_radius2, "escape_radius": hyb.classify.escape_radius},
        "plan": {k: getattr(plan, k) for k in plan.__dataclass_fields__},
        "timings": ctx.timings,
    }
    doc = {"meta": meta, "claims": claims, "figures": figures}
    if not quick:
        doc["figure_copies"] = write_small_copies(report_figures(doc), report_path.parent / FIGURE_COPIES)
    meta["total_seconds"] = time.perf_counter() - t0
    doc = _clean(doc)
    atomic_write_text(out / JSON_NAME, json.dumps(doc, indent=2, allow_nan=False) + "\n")
    atomic_write_text(report_path, render_report(doc, report_path))
    return doc
