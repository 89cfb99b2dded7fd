"""The strict base model and the shared field types of every mulebot message.

Conventions: SI units, radians, integer nanoseconds, REP-103 frames (x forward, y left, z up). A field
name carries its frame and unit (``foot_in_base_m``, ``velocity_rad_s``, ``stamp_ns``).

Strictness: no unknown fields, no NaN or infinity anywhere (also inside lists, tuples and dicts), no
string-to-number or number-to-bool coercion. Two deliberate relaxations: an int is accepted where a float
is expected (JSON ``1`` for ``1.0``), and a vector tuple (:data:`Vec3`, :data:`Quat`) also accepts any
sequence, such as a JSON array, a Python list or a numpy array; its items stay strict floats.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, GetJsonSchemaHandler, Strict
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import PydanticCustomError, core_schema

from mulebot.robot.names import ALL_JOINTS, FOOT_FRAMES, TOOL_FRAMES

QUATERNION_NORM_TOLERANCE = 1e-6
"""How far from 1 the norm of a quaternion may be."""

STAMP_NS_MAX = 2**63 - 1
"""The largest stamp: it fits a signed 64-bit integer (year 2262)."""

KINEMATIC_FRAMES: tuple[str, ...] = FOOT_FRAMES + TOOL_FRAMES
"""The frames that FK reports: the foot centres, then the tool frames."""


class StrictModel(BaseModel):
    """Base of every mulebot message: frozen, no unknown fields, finite floats, no type coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)

    @classmethod
    def schema_name(cls) -> str:
        """The schema name that recordings register for this message: ``mulebot.<ClassName>``."""
        return f"mulebot.{cls.__name__}"


class _PropertyNames:
    """JSON-schema annotation: the keys a dict field may use, as ``propertyNames.enum``."""

    def __init__(self, names: Iterable[str]) -> None:
        self.names = list(names)

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        json_schema = handler(schema)
        json_schema["propertyNames"] = {"enum": self.names}
        return json_schema


def _names_checker(kind: str, valid: tuple[str, ...]) -> AfterValidator:
    """An after-validator that rejects dict keys outside ``valid`` and lists the valid ones."""
    valid_set = frozenset(valid)

    def check(value: dict[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(value) - valid_set)
        if unknown:
            raise PydanticCustomError(
                "unknown_name",
                "unknown {kind} name(s) {unknown}; valid names: {valid}",
                {"kind": kind, "unknown": ", ".join(unknown), "valid": ", ".join(valid)},
            )
        return value

    return AfterValidator(check)


def _unit_norm(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise PydanticCustomError(
            "quaternion_norm",
            "quaternion (x, y, z, w) must have unit norm within {tolerance}, got norm {norm}",
            {"tolerance": QUATERNION_NORM_TOLERANCE, "norm": norm},
        )
    return q


StampNs = Annotated[int, Field(ge=0, le=STAMP_NS_MAX)]
"""A time in integer nanoseconds (sim time, unless the field says wall clock)."""

Vec3 = Annotated[tuple[float, float, float], Strict(False)]
"""A 3-vector (x, y, z); the frame and unit are in the field name."""

Quat = Annotated[tuple[float, float, float, float], Strict(False), AfterValidator(_unit_norm)]
"""A unit quaternion in (x, y, z, w) order."""

DEFAULT_ROBOT = "mule1"
"""The robot id every command and service uses unless told otherwise."""
ROBOT_ID_PATTERN = r"[a-z0-9][a-z0-9_-]{0,62}"
"""What a robot id looks like: it becomes one segment of a key expression."""

RobotId = Annotated[str, Field(pattern=f"^{ROBOT_ID_PATTERN}$")]
"""A robot id as used in key expressions: lower-case letters, digits, ``_`` and ``-``."""

JointPositions = Annotated[dict[str, float], _names_checker("joint", ALL_JOINTS), _PropertyNames(ALL_JOINTS)]
"""Joint name -> value; every key must be in ``mulebot.robot.names.ALL_JOINTS``."""


class Pose(StrictModel):
    """The pose of a frame: its origin and orientation in the parent frame that the owning field names."""

    position_m: Vec3 = Field(description="Origin of the frame in the parent frame, m.")
    orientation_xyzw: Quat = Field(description="Orientation of the frame in the parent frame, (x, y, z, w).")


FramePoses = Annotated[dict[str, Pose], _names_checker("frame", KINEMATIC_FRAMES), _PropertyNames(KINEMATIC_FRAMES)]
"""Frame name -> pose; every key must be a foot frame or a tool frame of ``mulebot.robot.names``."""
