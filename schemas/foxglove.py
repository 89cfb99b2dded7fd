"""Foxglove's ``FrameTransforms`` and ``SceneUpdate`` messages, field for field as their official schemas.

The JSON-schema text that recordings register for them is Foxglove's own, shipped verbatim in
``schemas/foxglove_jsonschema/`` (see the SOURCE.md there). Every field of the official schemas is
required, so every field here is serialised, defaults included. Foxglove's units are the same as ours
(metres, REP-103 frames); colours are RGBA in [0, 1]. Cylinders and 3-D models are not used by mulebot:
those two lists are always empty.
"""

from __future__ import annotations

import functools
from importlib import resources
from typing import Annotated, ClassVar, Final, Literal

from pydantic import Field, Strict

from mulebot.schemas.base import StrictModel

NS_PER_S = 1_000_000_000
LINE_STRIP: Final = 0
"""``LinePrimitive.type``: connected points 0-1, 1-2, ..."""
LINE_LOOP: Final = 1
"""``LinePrimitive.type``: a closed polygon, e.g. the support polygon."""
LINE_LIST: Final = 2
"""``LinePrimitive.type``: separate segments 0-1, 2-3, ..."""
DELETE_MATCHING_ID: Final = 0
"""``SceneEntityDeletion.type``: delete the entity with ``id``."""
DELETE_ALL: Final = 1
"""``SceneEntityDeletion.type``: delete every entity on the channel."""

Unused = Annotated[tuple[()], Strict(False)]
"""A primitive list that mulebot never fills (cylinders, models): always ``[]``."""


@functools.cache
def official_schema_text(schema_name: str) -> str:
    """The verbatim official JSON schema of ``schema_name`` (e.g. ``"foxglove.SceneUpdate"``)."""
    short = schema_name.removeprefix("foxglove.")
    return resources.files("mulebot.schemas").joinpath("foxglove_jsonschema", f"{short}.json").read_text("utf-8")


class Time(StrictModel):
    """A timestamp: whole seconds and nanoseconds (Foxglove ``time``)."""

    sec: int = Field(ge=0, le=2**32 - 1, description="Seconds.")
    nsec: int = Field(ge=0, le=NS_PER_S - 1, description="Nanoseconds past sec.")

    @classmethod
    def from_ns(cls, stamp_ns: int) -> Time:
        """The Time of a stamp in integer nanoseconds."""
        sec, nsec = divmod(stamp_ns, NS_PER_S)
        return cls(sec=sec, nsec=nsec)


class Duration(StrictModel):
    """A signed duration: seconds and nanoseconds (Foxglove ``duration``); zero means forever."""

    sec: int = Field(default=0, ge=-(2**31), le=2**31 - 1, description="Seconds.")
    nsec: int = Field(default=0, ge=0, le=NS_PER_S - 1, description="Nanoseconds added to sec.")


class Vector3(StrictModel):
    """A vector or size, m."""

    x: float
    y: float
    z: float


class Point3(StrictModel):
    """A point, m."""

    x: float
    y: float
    z: float


class Quaternion(StrictModel):
    """A rotation quaternion; identity by default."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


class Pose(StrictModel):
    """A position and orientation in the entity's frame."""

    position: Vector3
    orientation: Quaternion = Field(default_factory=Quaternion)


class Color(StrictModel):
    """An RGBA colour, each channel in [0, 1]."""

    r: float = Field(ge=0.0, le=1.0)
    g: float = Field(ge=0.0, le=1.0)
    b: float = Field(ge=0.0, le=1.0)
    a: float = Field(default=1.0, ge=0.0, le=1.0)


class KeyValuePair(StrictModel):
    """One metadata entry of an entity."""

    key: str
    value: str


class FoxgloveMessage(StrictModel):
    """Base of the top-level Foxglove messages: they register Foxglove's name and official schema."""

    foxglove_schema: ClassVar[str]

    @classmethod
    def schema_name(cls) -> str:
        """Foxglove's schema name, e.g. ``foxglove.SceneUpdate``."""
        return cls.foxglove_schema

    @classmethod
    def official_schema(cls) -> str:
        """The verbatim official JSON schema text."""
        return official_schema_text(cls.foxglove_schema)


class FrameTransform(StrictModel):
    """The pose of ``child_frame_id`` in ``parent_frame_id``."""

    timestamp: Time
    parent_frame_id: str = Field(min_length=1)
    child_frame_id: str = Field(min_length=1)
    translation: Vector3 = Field(description="Child origin in the parent frame, m.")
    rotation: Quaternion = Field(description="Child orientation in the parent frame.")


class FrameTransforms(FoxgloveMessage):
    """``foxglove.FrameTransforms``: a batch of transforms, e.g. world -> base -> feet and tools."""

    foxglove_schema: ClassVar[str] = "foxglove.FrameTransforms"
    transforms: list[FrameTransform]


class ArrowPrimitive(StrictModel):
    """An arrow from ``pose.position`` along the pose's +x."""

    pose: Pose
    shaft_length: float = Field(ge=0.0)
    shaft_diameter: float = Field(ge=0.0)
    head_length: float = Field(ge=0.0)
    head_diameter: float = Field(ge=0.0)
    color: Color


class CubePrimitive(StrictModel):
    """A box centred on ``pose``, e.g. a terrain block or a parcel."""

    pose: Pose
    size: Vector3 = Field(description="Edge lengths along the pose's x, y, z, m.")
    color: Color


class SpherePrimitive(StrictModel):
    """An ellipsoid centred on ``pose``, e.g. a foot."""

    pose: Pose
    size: Vector3 = Field(description="Diameters along the pose's x, y, z, m.")
    color: Color


class LinePrimitive(StrictModel):
    """A polyline, e.g. the support polygon (``type=LINE_LOOP``)."""

    type: Literal[0, 1, 2] = Field(description="LINE_STRIP, LINE_LOOP or LINE_LIST.")
    pose: Pose
    thickness: float = Field(ge=0.0, description="Width, m (or px when scale_invariant).")
    scale_invariant: bool = False
    points: list[Point3]
    color: Color
    colors: list[Color] = Field(default_factory=list, description="Per-point colours; empty: use color.")
    indices: list[int] = Field(default_factory=list, description="Point order; empty: in order.")


class TriangleListPrimitive(StrictModel):
    """Triangles, three points each, e.g. a terrain mesh."""

    pose: Pose
    points: list[Point3]
    color: Color
    colors: list[Color] = Field(default_factory=list)
    indices: list[int] = Field(default_factory=list)


class TextPrimitive(StrictModel):
    """A text label."""

    pose: Pose
    billboard: bool = True
    font_size: float = Field(gt=0.0)
    scale_invariant: bool = True
    color: Color
    text: str


class SceneEntity(StrictModel):
    """A visual element made of primitives, all in ``frame_id``."""

    timestamp: Time
    frame_id: str = Field(min_length=1)
    id: str = Field(description="Replaces an earlier entity with the same id on the channel.")
    lifetime: Duration = Field(default_factory=Duration, description="Zero: until replaced or deleted.")
    frame_locked: bool = False
    metadata: list[KeyValuePair] = Field(default_factory=list)
    arrows: list[ArrowPrimitive] = Field(default_factory=list)
    cubes: list[CubePrimitive] = Field(default_factory=list)
    spheres: list[SpherePrimitive] = Field(default_factory=list)
    cylinders: Unused = ()
    lines: list[LinePrimitive] = Field(default_factory=list)
    triangles: list[TriangleListPrimitive] = Field(default_factory=list)
    texts: list[TextPrimitive] = Field(default_factory=list)
    models: Unused = ()


class SceneEntityDeletion(StrictModel):
    """Delete earlier entities: one by id, or all on the channel."""

    timestamp: Time
    type: Literal[0, 1] = Field(description="DELETE_MATCHING_ID or DELETE_ALL.")
    id: str = ""


class SceneUpdate(FoxgloveMessage):
    """``foxglove.SceneUpdate``: deletions first, then new or replaced entities."""

    foxglove_schema: ClassVar[str] = "foxglove.SceneUpdate"
    deletions: list[SceneEntityDeletion] = Field(default_factory=list)
    entities: list[SceneEntity] = Field(default_factory=list)
