"""Zenoh key-expression matching for include/exclude filters, in plain Python (no Zenoh needed).

Zenoh's rules: chunks are separated by ``/``; ``*`` matches exactly one chunk, ``**`` zero or more
chunks, and ``$*`` inside a chunk any run of characters within it (``state/j$*`` matches
``state/joints``). Only the "includes a concrete key" relation is needed here.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass

from mulebot.errors import ConfigError

_FORBIDDEN = re.compile(r"[#?\s]|\$(?!\*)")


def check_keyexpr(expr: str) -> str:
    """``expr`` if it is a valid key expression, else ConfigError naming the problem."""
    chunks = expr.split("/")
    problem = None
    if not expr or "" in chunks:
        problem = "empty chunk (leading, trailing or double '/')"
    elif _FORBIDDEN.search(expr):
        problem = "'#', '?', whitespace and a '$' not followed by '*' are not allowed"
    elif any(("**" in c and c != "**") or ("*" in c.replace("$*", "") and c not in ("*", "**")) for c in chunks):
        problem = "'*' and '**' must be a whole chunk (use '$*' inside a chunk)"
    elif any(c == "$*" or "$*$*" in c for c in chunks):
        problem = "not canonical: write a whole-chunk '$*' as '*' and '$*$*' as '$*'"
    if problem is not None:
        raise ConfigError(f"bad key expression {expr!r}: {problem}", keyexpr=expr)
    return expr


@functools.cache
def _chunk_regex(chunk: str) -> re.Pattern[str]:
    return re.compile("[^/]*".join(re.escape(part) for part in chunk.split("$*")))


def _chunk_matches(pattern: str, chunk: str) -> bool:
    if pattern == "*":
        return True
    if "$*" in pattern:
        return _chunk_regex(pattern).fullmatch(chunk) is not None
    return pattern == chunk


def _matches(pattern: tuple[str, ...], key: tuple[str, ...]) -> bool:
    if not pattern:
        return not key
    head, rest = pattern[0], pattern[1:]
    if head == "**":
        return any(_matches(rest, key[i:]) for i in range(len(key) + 1))
    return bool(key) and _chunk_matches(head, key[0]) and _matches(rest, key[1:])


@functools.lru_cache(maxsize=4096)
def includes(expr: str, key: str) -> bool:
    """True if the key expression ``expr`` matches the concrete ``key`` (cached: a bus has few keys)."""
    return _matches(tuple(expr.split("/")), tuple(key.split("/")))


@dataclass(frozen=True)
class KeyFilter:
    """Keeps a key matched by an ``include`` expression (any key if there are none) and by no ``exclude``."""

    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()

    @classmethod
    def of(cls, include: Sequence[str], exclude: Sequence[str]) -> KeyFilter:
        """A filter from flag values, each checked."""
        return cls(tuple(check_keyexpr(e) for e in include), tuple(check_keyexpr(e) for e in exclude))

    def __call__(self, key: str) -> bool:
        if self.include and not any(includes(e, key) for e in self.include):
            return False
        return not any(includes(e, key) for e in self.exclude)
