"""Did-you-mean suggestions for a misspelt name (a parameter, a state coordinate, a function).

One rule everywhere: names that differ from the word only in case come first (``k`` -> ``K``);
otherwise the close matches of :func:`difflib.get_close_matches` (at most three).
"""

from __future__ import annotations

import difflib
from typing import Iterable


def close_names(word: str, candidates: Iterable[str]) -> list[str]:
    """The names among ``candidates`` that ``word`` most likely misspells (possibly none)."""
    candidates = sorted(set(candidates))
    same_but_case = [c for c in candidates if c.lower() == word.lower()]
    return same_but_case or difflib.get_close_matches(word, candidates, n=3, cutoff=0.6)


def did_you_mean(matches: list[str]) -> str:
    """``did you mean 'a'?`` or ``did you mean 'a', 'b' or 'c'?`` for non-empty ``matches``."""
    quoted = [repr(m) for m in matches]
    if len(quoted) == 1:
        return f"did you mean {quoted[0]}?"
    return f"did you mean {', '.join(quoted[:-1])} or {quoted[-1]}?"


def unknown_name_hint(word: str, known: Iterable[str], limit: int = 12) -> str:
    """What to say after "``word`` is not a ...": a did-you-mean, else the known names."""
    known = list(dict.fromkeys(known))
    matches = close_names(word, known)
    if matches:
        return did_you_mean(matches)
    if not known:
        return "there are none"
    shown = ", ".join(known[:limit]) + (f", ... ({len(known) - limit} more)" if len(known) > limit else "")
    return f"expected one of {shown}"


__all__ = ["close_names", "did_you_mean", "unknown_name_hint"]
