"""The key-expression registry: concrete keys from patterns, the spec of a concrete key, the doc table.

A pattern names its variable parts with placeholders: ``<robot>`` (a robot id such as ``mule1``) and
``<service>`` (a service name). ``kind`` is ``pub`` (put/subscribe of ``model``), ``query`` (a get whose
payload is ``model``, answered with ``reply_model``, or ``ErrorReply`` on any error) or ``liveliness`` (a
token declared while the service runs; a get on the same key answers ``model``). For a query,
``publishers`` are the services that declare the queryable and ``subscribers`` the expected callers.

The table in ``docs/keyexprs.md`` is generated: ``python -m mulebot.schemas.registry > docs/keyexprs.md``.
"""

from __future__ import annotations

import difflib
import functools
import re

from mulebot.errors import ConfigError, UnknownNameError
from mulebot.schemas.base import ROBOT_ID_PATTERN, StrictModel
from mulebot.schemas.error_reply import ErrorReply
from mulebot.schemas.health import SERVICES
from mulebot.schemas.topology import (
    ALIVE,
    CLOCK,
    CMD_ARM_GOAL,
    CMD_BODY,
    CMD_FEET,
    CMD_GAIT,
    CMD_JOINTS,
    CMD_VELOCITY,
    FK,
    IK_ARM,
    IK_ARM_BATCH,
    IK_LEG,
    IK_LEG_BATCH,
    MISSION_CANCEL,
    MISSION_DELIVER,
    MISSION_RESULT,
    MISSION_STAGE,
    MISSION_STATUS,
    RECORDER_CONTROL,
    REPLAYERS,
    SIM_CONTROL,
    SPECS,
    STATE_ARM_STATUS,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_FRAMES,
    STATE_JOINTS,
    STATE_OBJECTS,
    STATE_SNAPSHOT,
    VIZ_SCENE,
    VIZ_TF,
    KeySpec,
)

__all__ = [
    "ALIVE", "CLOCK", "CMD_ARM_GOAL", "CMD_BODY", "CMD_FEET", "CMD_GAIT", "CMD_JOINTS", "CMD_VELOCITY", "FK", "IK_ARM",
    "IK_ARM_BATCH", "IK_LEG", "IK_LEG_BATCH", "MISSION_CANCEL", "MISSION_DELIVER", "MISSION_RESULT", "MISSION_STAGE",
    "MISSION_STATUS", "RECORDER_CONTROL", "RESERVED_ROBOT_IDS", "SIM_CONTROL",
    "STATE_ARM_STATUS", "STATE_BASE", "STATE_CONTACTS", "STATE_FRAMES", "STATE_JOINTS", "STATE_OBJECTS",
    "STATE_SNAPSHOT", "VIZ_SCENE", "VIZ_TF", "KeySpec",
    "all_models", "all_specs", "key_for", "liveliness_selector", "markdown_table", "match_key",
    "model_for_key", "render_doc", "spec_for_key",
]  # fmt: skip

ROBOT_ID = re.compile(ROBOT_ID_PATTERN)
RESERVED_ROBOT_IDS = frozenset({"ik", "fk"})
"""Robot ids that would make ``mulebot/<robot>/...`` keys ambiguous with the robot-independent ones."""


def all_specs() -> tuple[KeySpec, ...]:
    """Every key-expression spec, in table order."""
    return SPECS


def all_models() -> tuple[type[StrictModel], ...]:
    """Every message model on the bus (payloads, replies and ErrorReply), each once, in table order."""
    models: list[type[StrictModel]] = []
    for spec in SPECS:
        models += [m for m in (spec.model, spec.reply_model) if m is not None and m not in models]
    return (*models, ErrorReply)


def _check_value(name: str, value: str) -> None:
    if name == "robot" and (not ROBOT_ID.fullmatch(value) or value in RESERVED_ROBOT_IDS):
        raise ConfigError(
            f"bad robot id {value!r}: use lower-case letters, digits, '_' and '-', and not ik or fk",
            robot=value,
        )
    if name == "service" and value not in SERVICES:
        raise UnknownNameError(f"unknown service {value!r}", service=value, valid=list(SERVICES))


def key_for(pattern: str, robot: str | None = None, **params: str) -> str:
    """The concrete key of a registered ``pattern``, e.g. ``key_for(STATE_JOINTS, robot="mule7")``.

    ``robot`` is ignored by patterns without ``<robot>``, so one call fits every pattern.
    """
    if pattern not in {spec.pattern for spec in SPECS}:
        close = difflib.get_close_matches(pattern, [s.pattern for s in SPECS], n=3)
        raise UnknownNameError(f"unregistered key pattern {pattern!r}; closest: {close}", pattern=pattern)
    needed = set(re.findall(r"<([a-z]+)>", pattern))
    values = dict(params)
    if "robot" in needed and robot is not None:
        values["robot"] = robot
    if set(values) != needed:
        raise ConfigError(f"{pattern!r} needs exactly {sorted(needed)}, got {sorted(values)}", pattern=pattern)
    key = pattern
    for name, value in values.items():
        _check_value(name, value)
        key = key.replace(f"<{name}>", value)
    return key


@functools.cache
def _regex(pattern: str) -> re.Pattern[str]:
    parts = re.split(r"(<[a-z]+>)", pattern)
    groups = {"<robot>": rf"(?P<robot>{ROBOT_ID.pattern})", "<service>": f"(?P<service>{'|'.join(SERVICES)})"}
    return re.compile("".join(groups.get(p, re.escape(p)) for p in parts))


def match_key(key: str) -> tuple[KeySpec, dict[str, str]]:
    """The spec of a concrete ``key`` and its placeholder values, e.g. ``{"robot": "mule7"}``."""
    for spec in SPECS:
        found = _regex(spec.pattern).fullmatch(key)
        if found and found.groupdict().get("robot") not in RESERVED_ROBOT_IDS:
            return spec, found.groupdict()
    parts = key.split("/")
    if len(parts) > 2 and parts[1] not in RESERVED_ROBOT_IDS:
        parts[1] = "<robot>"
    patterns = [spec.pattern for spec in SPECS]
    close = difflib.get_close_matches("/".join(parts), patterns, n=3, cutoff=0.5)
    raise UnknownNameError(
        f"no registered key expression matches {key!r}; closest patterns: {', '.join(close) or 'none'}",
        key=key,
        close=close,
    )


def spec_for_key(key: str) -> KeySpec:
    """The spec of a concrete key; UnknownNameError (listing close patterns) if none matches."""
    return match_key(key)[0]


def model_for_key(key: str) -> type[StrictModel]:
    """The payload model of a concrete key (for a query: the request model)."""
    return spec_for_key(key).model


def liveliness_selector(robot: str) -> str:
    """The selector of every service's liveliness token on ``robot``: ``mulebot/<robot>/alive/*``."""
    _check_value("robot", robot)
    return f"mulebot/{robot}/alive/*"


def _types(spec: KeySpec) -> str:
    if spec.kind == "query" and spec.reply_model is not None:
        return f"`{spec.schema_name}` → `{spec.reply_model.schema_name()}` / `{ErrorReply.schema_name()}`"
    if spec.kind == "liveliness":
        return f"token; get → `{spec.schema_name}`"
    return f"`{spec.schema_name}`"


def markdown_table() -> str:
    """The one table of the key-expression space, as GitHub markdown."""
    rows = ["| key | kind | message type(s) | publishers / servers | subscribers / callers | description |"]
    rows.append("| --- | --- | --- | --- | --- | --- |")
    for spec in SPECS:
        cells = [f"`{spec.pattern}`", spec.kind, _types(spec), ", ".join(spec.publishers)]
        cells += [", ".join(spec.subscribers), spec.description]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows) + "\n"


def render_doc() -> str:
    """The whole of ``docs/keyexprs.md``: a short header and :func:`markdown_table`."""
    header = (
        "# Key expressions\n\n"
        "Generated by `python -m mulebot.schemas.registry > docs/keyexprs.md` from `schemas/topology.py`; "
        "do not edit.\n\n"
        "`<robot>` is the robot id (e.g. `mule1`), `<service>` a service name. `pub`: put/subscribe. "
        "`query`: a get with the request as payload; it answers the reply, or `mulebot.ErrorReply` on any "
        "error. `liveliness`: a token declared while the service runs. Payloads are JSON; each message type "
        "is the JSON schema that `mulebot.schemas.export` writes (`foxglove.*`: Foxglove's official schemas).\n\n"
        "Each service's declarations are checked against this table both ways (tests/test_topology_nodes.py). "
        "The recorder subscribes `mulebot/**` and is listed on every `pub` key; "
        f"{', '.join(REPLAYERS)} puts recorded samples back on their keys, standing in for their publishers, "
        "and is listed on none.\n\n"
    )
    return header + markdown_table()


if __name__ == "__main__":
    print(render_doc(), end="")
