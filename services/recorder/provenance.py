"""What every recording carries besides its messages: the robot spec, the software, the command line, the URDF.

Each part of a split recording carries all of it, so any one file stands alone.
"""

from __future__ import annotations

import json
import platform
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, version

from mulebot import __version__
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.robot.urdf import COMMITTED_URDF_NAME, urdf_text

URDF_MEDIA_TYPE = "application/xml"


@dataclass(frozen=True)
class Attachment:
    """A file stored inside the recording."""

    name: str
    media_type: str
    data: bytes


@dataclass(frozen=True)
class Provenance:
    """Metadata records (name -> string map) and attachments written at the start of every part."""

    metadata: Mapping[str, Mapping[str, str]]
    attachments: tuple[Attachment, ...]


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"


def software_versions() -> dict[str, str]:
    """The versions of mulebot, Python, Zenoh and MCAP that wrote the file."""
    return {
        "mulebot": __version__,
        "python": platform.python_version(),
        "zenoh": _package_version("eclipse-zenoh"),
        "mcap": _package_version("mcap"),
        "platform": platform.platform(),
    }


def provenance(argv: Sequence[str], robot: str, spec: RobotSpec = DEFAULT_SPEC) -> Provenance:
    """The metadata (``robot_spec``, ``software``, ``command_line``) and the URDF attachment of a recording."""
    metadata = {
        "robot_spec": {"name": spec.name, "json": json.dumps(asdict(spec), sort_keys=True)},
        "software": software_versions(),
        "command_line": {"argv": shlex.join(argv), "robot": robot},
    }
    urdf = Attachment(name=COMMITTED_URDF_NAME, media_type=URDF_MEDIA_TYPE, data=urdf_text(spec).encode("utf-8"))
    return Provenance(metadata=metadata, attachments=(urdf,))
