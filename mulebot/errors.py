"""The one exception hierarchy of mulebot.

Every error the stack raises on purpose derives from :class:`MulebotError`. Each carries a stable
machine-readable ``code`` and a ``details`` dict with the numbers needed to act on it (which limb,
how far, which limit), so that a service can turn it into an error reply without losing anything.
"""

from __future__ import annotations

from typing import Any


class MulebotError(Exception):
    """Base class of every deliberate mulebot error."""

    code = "mulebot_error"

    def __init__(self, message: str, **details: Any) -> None:
        super().__init__(message)
        self.message = message
        self.details: dict[str, Any] = details

    def to_dict(self) -> dict[str, Any]:
        """The error as a flat JSON-ready dict: ``{"error": code, "message": ..., **details}``."""
        return {"error": self.code, "message": self.message, **self.details}


class KinematicsError(MulebotError):
    """A kinematics request that has no valid answer."""

    code = "kinematics_error"


class NonFiniteInputError(KinematicsError):
    """An input held NaN or infinity."""

    code = "non_finite_input"


class UnreachableTargetError(KinematicsError):
    """The target lies outside the limb's reachable annulus; ``distance_m`` says by how much."""

    code = "unreachable"


class OutOfPlaneError(KinematicsError):
    """The target is off the limb's plane of motion (pitch joints only); ``distance_m`` says by how much."""

    code = "out_of_plane"


class JointLimitError(KinematicsError):
    """Every solution breaks a joint limit; ``excess_rad`` says by how much for the best branch."""

    code = "joint_limit"


class UnknownNameError(MulebotError):
    """A limb, joint or frame name that the robot does not have."""

    code = "unknown_name"


class ConfigError(MulebotError):
    """Bad configuration or command-line input."""

    code = "config_error"


class RecordingError(MulebotError):
    """An MCAP file that cannot be written, read or recovered."""

    code = "recording_error"


class ServiceError(MulebotError):
    """A service that cannot be reached or that answered with an error."""

    code = "service_error"


class ServiceLostError(ServiceError):
    """A service the caller depends on went away mid-task (its liveliness token dropped, or it fell silent)."""

    code = "service_lost"


class MissionCancelledError(MulebotError):
    """A mission was cancelled; the stage it interrupted fails with this, and the safe stance follows."""

    code = "cancelled"


class RemoteError(ServiceError):
    """A task another service reported as failed; ``code`` is that service's error code (``grasp_slipped``...)."""

    def __init__(self, code: str, message: str, **details: Any) -> None:
        super().__init__(message, **details)
        self.code = code
