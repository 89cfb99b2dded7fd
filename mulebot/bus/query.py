"""Queries: a queryable that turns every bad request into a typed error reply, and a JSON query client.

Server side, :func:`declare_json_queryable` parses each query's payload into the request model and calls
the handler, which returns the reply model. Every failure is answered with ``reply_err`` and an
:class:`~mulebot.schemas.error_reply.ErrorReply` (JSON): ``invalid_json`` (not JSON, not UTF-8, or no payload),
``invalid_request`` (a pydantic validation error, with the field errors), a :class:`MulebotError`'s own
code and details (``unreachable``, ``out_of_plane``, ``unknown_name``, ...), or ``internal`` for anything
else (also logged with its traceback). The handler never crashes the service and never goes unanswered.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any, TypeVar, overload

import zenoh
from pydantic import BaseModel

from mulebot.bus.context import JSON, ServiceContext, should_log
from mulebot.errors import MulebotError, ServiceError
from mulebot.schemas.base import StrictModel
from mulebot.schemas.error_reply import ErrorReply, parse_request
from mulebot.schemas.registry import spec_for_key

Req = TypeVar("Req", bound=StrictModel)
Rep = TypeVar("Rep", bound=StrictModel)

DEFAULT_TIMEOUT_S = 10.0


def _error_reply(
    key: str,
    query: zenoh.Query,
    handler: Callable[[Any], BaseModel],
    request_model: type[StrictModel],
) -> ErrorReply | None:
    """Answer ``query`` with the handler's reply; return the ErrorReply to send instead, if any."""
    payload = query.payload
    if payload is None:
        return ErrorReply.invalid_json("the query has no payload")
    parsed = parse_request(request_model, payload.to_bytes())
    if isinstance(parsed, ErrorReply):
        return parsed
    try:
        reply = handler(parsed)
    except MulebotError as exc:
        return ErrorReply.from_error(exc)
    query.reply(key, reply.model_dump_json(), encoding=JSON)
    return None


def declare_json_queryable(
    ctx: ServiceContext, key: str, request_model: type[Req], handler: Callable[[Req], BaseModel]
) -> zenoh.Queryable[None]:
    """Serve ``key`` (a pattern or a concrete key): JSON ``request_model`` in, ``handler``'s model out."""
    concrete = ctx.resolve(key)

    def on_query(query: zenoh.Query) -> None:
        try:
            error = _error_reply(concrete, query, handler, request_model)
        except Exception as exc:
            ctx.log.exception("query handler failed", key=concrete)
            error = ErrorReply(error="internal", message=f"{type(exc).__name__}: {exc}")
        if error is None:
            return
        n = ctx.count(f"query_error:{concrete}:{error.error}")
        if should_log(n):
            ctx.log.info("query answered with an error", key=concrete, error=error.error, count=n)
        try:
            query.reply_err(error.model_dump_json(), encoding=JSON)
        except Exception:
            ctx.log.exception("cannot send the error reply", key=concrete)

    return ctx.declare_queryable(concrete, on_query)


def _body(payload: BaseModel | Mapping[str, Any] | bytes | str) -> bytes | str:
    if isinstance(payload, BaseModel):
        return payload.model_dump_json()
    if isinstance(payload, bytes | str):
        return payload
    return json.dumps(payload)


@overload
def query_json(
    session: zenoh.Session,
    key: str,
    payload: BaseModel | Mapping[str, Any] | bytes | str,
    timeout_s: float = ...,
    *,
    reply_model: type[Rep],
) -> Rep: ...
@overload
def query_json(
    session: zenoh.Session,
    key: str,
    payload: BaseModel | Mapping[str, Any] | bytes | str,
    timeout_s: float = ...,
    *,
    reply_model: None = ...,
) -> StrictModel: ...
def query_json(
    session: zenoh.Session,
    key: str,
    payload: BaseModel | Mapping[str, Any] | bytes | str,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    *,
    reply_model: type[StrictModel] | None = None,
) -> StrictModel:
    """Query ``key`` with a JSON payload; return the first reply as ``reply_model`` (default: the registry's).

    ``payload`` is a model, a dict (sent as JSON) or raw bytes/str (sent as is). Raises ServiceError when
    nothing answers within ``timeout_s`` (details: ``key``, ``timeout_s``) or when the service answers
    with an error (details: ``key`` and ``reply``, the ErrorReply as a dict, e.g. ``reply["error"]``).
    """
    model = reply_model or spec_for_key(key).reply_model
    if model is None:
        raise ServiceError(f"{key!r} is not a query key and no reply_model was given", key=key)
    for reply in session.get(key, payload=_body(payload), encoding=JSON, timeout=timeout_s):
        if reply.ok is not None:
            return model.model_validate_json(reply.ok.payload.to_bytes())
        if reply.err is None:
            continue
        raw = reply.err.payload.to_bytes()
        try:
            error = ErrorReply.model_validate_json(raw).model_dump()
        except ValueError:
            error = {"error": "unparsed_error", "message": raw.decode("utf-8", "replace")}
        raise ServiceError(f"{key}: [{error['error']}] {error['message']}", key=key, reply=error)
    raise ServiceError(
        f"no reply on {key!r} within {timeout_s} s: is the service running and its liveliness token up?",
        key=key,
        timeout_s=timeout_s,
    )
