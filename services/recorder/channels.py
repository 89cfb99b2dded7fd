"""The schema a recorded key gets: the registry's for a registered key, a permissive one for any other.

Every channel is JSON (message encoding ``json``) with a JSON schema (schema encoding ``jsonschema``), so
Foxglove and any MCAP tool can decode it without mulebot installed. A key that matches no registered
pattern (a new or third-party publisher under ``mulebot/**``) is still recorded, under the schema ``{}``
(anything) named after the key itself, and reported by the writer.
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass
from typing import Final

from mulebot.errors import RecordingError, UnknownNameError
from mulebot.schemas.base import StrictModel
from mulebot.schemas.export import SCHEMA_ENCODING, schema_for
from mulebot.schemas.registry import spec_for_key

MESSAGE_ENCODING: Final = "json"
"""The MCAP message encoding of every recorded channel."""

PERMISSIVE_SCHEMA: Final = b"{}"
"""The JSON schema of an unregistered key: any JSON value."""


@dataclass(frozen=True)
class ChannelSchema:
    """The schema record of one channel."""

    name: str
    encoding: str
    data: bytes
    registered: bool
    """False for a key that matches no registered pattern (recorded with :data:`PERMISSIVE_SCHEMA`)."""


@functools.cache
def _model_schema(model: type[StrictModel]) -> ChannelSchema:
    name, text = schema_for(model)
    return ChannelSchema(name=name, encoding=SCHEMA_ENCODING, data=text.encode("utf-8"), registered=True)


def schema_for_key(key: str) -> ChannelSchema:
    """The schema of the channel of a concrete key; permissive (and ``registered=False``) if unregistered."""
    try:
        spec = spec_for_key(key)
    except UnknownNameError:
        return ChannelSchema(name=key, encoding=SCHEMA_ENCODING, data=PERMISSIVE_SCHEMA, registered=False)
    return _model_schema(spec.model)


_LEADING_STAMP = re.compile(rb'\{"stamp_ns":([0-9]{1,19})[,}]')
"""How every stamped mulebot message starts: pydantic writes fields in order and ``stamp_ns`` comes first."""


def payload_stamp_ns(payload: bytes) -> int | None:
    """The top-level integer ``stamp_ns`` of a JSON payload, or None if it has none.

    Fast path: a payload that starts as ``{"stamp_ns":<digits>`` (any stamped mulebot message) is taken
    as JSON without parsing it whole, which costs more than writing it. Any other payload is parsed, and
    RecordingError is raised if it is not JSON (it cannot be recorded on a ``json`` channel).
    """
    leading = _LEADING_STAMP.match(payload)
    if leading is not None:
        return int(leading.group(1))
    try:
        value = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RecordingError(f"payload is not JSON: {exc}", size=len(payload)) from exc
    stamp = value.get("stamp_ns") if isinstance(value, dict) else None
    return stamp if type(stamp) is int and stamp >= 0 else None
