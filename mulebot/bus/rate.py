"""A subscriber's rate of a stamped stream, chosen from the stamps alone (pure)."""

from __future__ import annotations

from dataclasses import dataclass, field

from mulebot.errors import ConfigError

NS_PER_S = 1_000_000_000


@dataclass
class StampRate:
    """Which messages of a stamped stream a subscriber takes: at ``rate_hz`` of message time, the first of each
    ``1 / rate_hz`` slot of stamps (slots counted from stamp 0); every one when ``rate_hz`` is 0.

    Slots, not "a period since the last one", so that the choice depends on the stamps alone: FK fed the
    recorded joint states again picks the same ones as the live FK did, wherever either started. ``would`` is
    the pre-filter for :meth:`ServiceContext.subscribe`'s ``wants`` (it reads the stamp before decoding).
    """

    rate_hz: float
    _slot_ns: int = field(default=0, repr=False)
    _slot: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not (self.rate_hz == 0 or 0 < self.rate_hz <= NS_PER_S):
            raise ConfigError(
                f"a stream rate must be 0 (every message) or positive, got {self.rate_hz} Hz", rate_hz=self.rate_hz
            )
        self._slot_ns = round(NS_PER_S / self.rate_hz) if self.rate_hz else 0

    def would(self, stamp_ns: int) -> bool:
        """Whether :meth:`due` would be true for ``stamp_ns`` (remembers nothing)."""
        return not self._slot_ns or stamp_ns // self._slot_ns != self._slot

    def due(self, stamp_ns: int) -> bool:
        """True when the message stamped ``stamp_ns`` is the first seen of its slot (then remembered)."""
        if not self.would(stamp_ns):
            return False
        if self._slot_ns:
            self._slot = stamp_ns // self._slot_ns
        return True
