"""The library's errors, in the two families the command line tells apart by exit code.

* :class:`UserError` (exit 2): the input is wrong and nothing was done: a config, a flag, an
  argument of the Python API, a file that is not a valid result. :class:`ConfigError` is the
  one raised for configs and arguments; its message is one short paragraph naming the file and
  the key.
* :class:`RunError` (exit 1): the input is fine, but the run could not go on: another live run
  holds the output (:class:`RunLockedError`), the cluster lost every worker that ran a tile
  (:class:`ClusterLostError`). Failures of the file system are ``OSError`` (exit 1 as well).

Both carry a message meant for the user. This module imports nothing, so the command line can
tell the families apart without loading the numerics.
"""

from __future__ import annotations

#: the longest message a ConfigError carries: whatever the input, an error stays a short paragraph
MAX_MESSAGE_CHARS = 1000


def shorten_message(message: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` when it has at most ``limit`` characters, else its longest prefix of whole
    sentences (or characters) that fits with a note saying that the rest is left out."""
    if len(message) <= limit:
        return message
    note = " ... (message shortened)"
    head = message[: limit - len(note)]
    cut = head.rfind(". ")
    return (head[: cut + 1] if cut > limit // 4 else head.rstrip()) + note


class HybridstabError(Exception):
    """Every error the library raises on purpose, with a message meant for the user."""


class UserError(HybridstabError, ValueError):
    """The input is wrong (exit 2)."""


class ConfigError(UserError):
    """Invalid user input: the message is one paragraph meant for the user, not a traceback, of at
    most :data:`MAX_MESSAGE_CHARS` characters (a longer one is cut after its last whole sentence
    that fits)."""

    def __init__(self, message: str):
        super().__init__(shorten_message(str(message)))


class RunError(HybridstabError, RuntimeError):
    """The input is fine, the run could not go on (exit 1)."""


class RunLockedError(RunError):
    """Another live process holds the run's lock: its files are left alone."""


class ClusterLostError(RunError):
    """The cluster could not finish a tile (every worker that ran it died)."""


__all__ = ["ClusterLostError", "ConfigError", "HybridstabError", "MAX_MESSAGE_CHARS", "RunError", "RunLockedError",
           "UserError", "shorten_message"]
