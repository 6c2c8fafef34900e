"""Dotted key paths into a config tree (the YAML's nested mappings): reading and setting a value
by path, and which file (or --set flag) each path came from."""

from __future__ import annotations

from typing import Sequence


class _Sources:
    """Which file (or --set flag) each key path came from, for error messages."""

    def __init__(self, main: str):
        self.main = main
        self.prefixes: list[tuple[tuple, str]] = []

    def add(self, prefix: tuple, origin: str) -> None:
        self.prefixes.append((prefix, origin))

    def origin(self, loc: Sequence) -> str:
        best, best_len = self.main, -1
        for prefix, origin in self.prefixes:
            if tuple(loc[: len(prefix)]) == prefix and len(prefix) >= best_len:
                best, best_len = origin, len(prefix)
        return best


def _get(tree: dict, path: tuple):
    node = tree
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _set(tree: dict, path: tuple, value) -> None:
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
