"""Pure: the bytes a terminal sends for key presses, as key names.

Arrow keys arrive as escape sequences (``ESC [ A`` in normal mode, ``ESC O A`` in application mode); every
other key used here is one byte. A sequence cut at the end of a read is kept for the next read.
"""

from __future__ import annotations

from typing import Final

ESC: Final = 0x1B
ARROWS: Final[dict[int, str]] = {ord("A"): "up", ord("B"): "down", ord("C"): "right", ord("D"): "left"}
NAMED: Final[dict[int, str]] = {ord(" "): "space", 0x03: "ctrl-c", 0x04: "ctrl-d", ESC: "escape"}


def parse_keys(data: bytes, *, final: bool = False) -> tuple[list[str], bytes]:
    """The keys in ``data`` and the bytes of an unfinished escape sequence at its end.

    ``final=True`` (no more bytes came): a lone or unfinished escape is the escape key. Printable characters are
    their lower-case selves (``W`` is ``w``); an escape sequence that is no arrow is dropped whole.
    """
    keys: list[str] = []
    i = 0
    while i < len(data):
        byte = data[i]
        if byte != ESC:
            keys.append(NAMED.get(byte) or chr(byte).lower())
            i += 1
            continue
        if i + 1 >= len(data) or (data[i + 1] in b"[O" and i + 2 >= len(data)):
            if not final:
                return keys, data[i:]
            keys.append("escape")
            break
        if data[i + 1] not in b"[O":
            keys.append("escape")
            i += 1
            continue
        end = i + 2
        while end < len(data) and not 0x40 <= data[end] <= 0x7E:  # CSI parameters, up to the final byte
            end += 1
        if end >= len(data):
            if not final:
                return keys, data[i:]
            break
        if data[end] in ARROWS and end == i + 2:
            keys.append(ARROWS[data[end]])
        i = end + 1
    return keys, b""
