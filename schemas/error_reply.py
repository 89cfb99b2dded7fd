"""The one error reply of every query, and the parse step that produces it for bad requests."""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import ConfigDict, Field, ValidationError

from mulebot.errors import MulebotError
from mulebot.schemas.base import StrictModel

M = TypeVar("M", bound=StrictModel)

MAX_LISTED_ERRORS = 20
"""How many field errors ``from_validation_error`` lists; ``error_count`` gives the total."""


def _dotted(loc: tuple[int | str, ...]) -> str:
    return ".".join(str(part) for part in loc) or "(root)"


class ErrorReply(StrictModel):
    """The reply of any query that failed: a stable code, a sentence, and the numbers to act on it.

    This one model allows extra fields (``extra="allow"``) because the details differ per error: ``leg``
    and ``distance_m`` for an unreachable target, ``joint`` and ``excess_rad`` for a joint limit,
    ``errors`` (a list of ``{loc, msg}``) for an invalid request. The code says which details to expect.
    """

    model_config = ConfigDict(extra="allow")

    error: str = Field(min_length=1, description="Machine-readable code, e.g. 'unreachable', 'invalid_request'.")
    message: str = Field(description="What went wrong, in one sentence a person can act on.")

    @classmethod
    def from_error(cls, exc: MulebotError) -> ErrorReply:
        """The reply for a deliberate mulebot error: its code, message and details."""
        return cls.model_validate(exc.to_dict())

    @classmethod
    def from_validation_error(cls, exc: ValidationError) -> ErrorReply:
        """``invalid_request`` (or ``invalid_json``) with a compact ``errors`` list of ``{loc, msg}``."""
        problems = exc.errors(include_url=False, include_context=False, include_input=False)
        if problems and all(p["type"] == "json_invalid" for p in problems):
            return cls.invalid_json(problems[0]["msg"])
        listed = [{"loc": _dotted(p["loc"]), "msg": p["msg"]} for p in problems[:MAX_LISTED_ERRORS]]
        first = listed[0] if listed else {"loc": "(root)", "msg": "invalid"}
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        return cls.model_validate(
            {
                "error": "invalid_request",
                "message": f"invalid {exc.title} request: {first['loc']}: {first['msg']}{more}",
                "model": exc.title,
                "error_count": len(problems),
                "errors": listed,
            }
        )

    @classmethod
    def invalid_json(cls, reason: str) -> ErrorReply:
        """``invalid_json``: the payload is not a JSON document (or not UTF-8)."""
        return cls(error="invalid_json", message=f"the payload is not valid JSON: {reason}")


def parse_request(model: type[M], payload: bytes | str) -> M | ErrorReply:
    """``payload`` parsed as ``model``, or the ErrorReply that a query should answer instead."""
    try:
        return model.model_validate_json(payload)
    except ValidationError as exc:
        return ErrorReply.from_validation_error(exc)


def error_details(reply: ErrorReply) -> dict[str, Any]:
    """The extra detail fields of ``reply`` (everything but ``error`` and ``message``)."""
    return dict(reply.model_extra or {})
