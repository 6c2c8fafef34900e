"""Error messages about configs: short excerpts of user values and one-paragraph summaries of
validation errors that name the file (or --set flag) and the dotted key."""

from __future__ import annotations

import re
from typing import Sequence

from pydantic import ValidationError

from ..excerpts import excerpt
from .keypaths import _Sources


class _ValueProblem(ValueError):
    """A validator's message that shows excerpts of the user's values, and ``problem``, the same
    without them (what is shown for values read from an included file)."""

    def __init__(self, message: str, problem: str):
        super().__init__(message)
        self.problem = problem


def _dotted(path: Sequence, limit: int = 120) -> str:
    """The dotted key ``path`` in at most ``limit`` characters."""
    text = ".".join(str(p) for p in path)
    return text if len(text) <= limit and text.isprintable() else excerpt(text, limit)


def _format_validation(err: ValidationError, sources: _Sources,
                       first: Sequence[tuple[str, str]] = ()) -> str:
    """The errors of ``err`` as one paragraph; ``first``: (key, message) pairs said before them,
    whose keys' own schema errors (e.g. the missing min of an axis that is no coordinate) are left out."""
    lines = [f"{sources.origin(tuple(k.split('.')))}: key {_dotted(k.split('.'))}: {m}." for k, m in first]
    covered = [tuple(k.split(".")) for k, _ in first]
    for e in err.errors():
        loc = [p for p in e["loc"] if not (isinstance(p, str) and p.startswith(("function-", "list[", "dict[")))]
        if any(tuple(map(str, loc[:len(c)])) == c for c in covered):
            continue
        origin = sources.origin(loc)
        # an included file's values are never echoed (a file included by mistake may hold secrets)
        included = origin != sources.main and not origin.startswith("--set")
        key = _shown_key(loc, included)
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key (not part of the config schema; check its spelling and nesting)"
        elif e["type"] == "missing":
            msg = "required key is missing"
        elif included and isinstance((e.get("ctx") or {}).get("error"), _ValueProblem):
            msg = e["ctx"]["error"].problem
        got = e.get("input")
        quiet = e["type"] == "missing" or isinstance(got, dict) or "got " in msg or included
        got_text = "" if quiet else f" (got {excerpt(got)})"
        lines.append(f"{origin}: key {key}: {msg}{got_text}.")
    uniq = list(dict.fromkeys(lines))
    return " ".join(uniq[:6]) + (f" ... and {len(uniq) - 6} more." if len(uniq) > 6 else "")


#: a key an error message names as written: a name, not arbitrary text
_KEY_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}")


def _shown_key(loc: Sequence, included: bool) -> str:
    """The dotted key of ``loc`` as an error names it, in one short line; in an included file,
    a key that is not a name (e.g. a line of a file included by mistake) is shown as ``<key>``."""
    parts = [str(p) if not included or isinstance(p, int) or _KEY_NAME.fullmatch(str(p)) else "<key>"
             for p in loc]
    return _dotted(parts) if parts else "(top level)"
