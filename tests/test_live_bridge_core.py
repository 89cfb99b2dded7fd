"""The bridge's pure core on bad client input: every malformed twist and bad service argument raises a
:class:`BridgeInputError` whose message names what was wrong, and nothing else gets out."""

from __future__ import annotations

import json
from collections.abc import Callable

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mulebot.apps.live.bridge_core import (
    BridgeInputError,
    TwistLimits,
    gait_command,
    reset_request,
    spawn_request,
    velocity_from_twist,
)
from mulebot.schemas.sim import SimControlRequest

MALFORMED_TWISTS = [
    (b"", "message"),
    (b"{not json", "message"),
    (b"[1, 2, 3]", "message"),
    (b'"hello"', "message"),
    (b'{"linear": {"x": "fast"}}', "linear.x"),
    (b'{"linear": {"x": NaN}}', "linear.x"),
    (b'{"angular": {"z": Infinity}}', "angular.z"),
    (b'{"linear": {"x": 1e999}}', "linear.x"),
    (b'{"linear": [0.1, 0, 0]}', "linear"),
    (b'{"linear": {"x": 0.1, "w": 1}}', "linear.w"),
    (b'{"speed": 0.1}', "speed"),
    (b'{"linear": {"x": null}}', "linear.x"),
]
"""(payload, the field its error must name); ``message``: the payload as a whole."""


@pytest.mark.parametrize(("payload", "field"), MALFORMED_TWISTS)
def test_a_malformed_twist_is_refused_naming_the_field(payload: bytes, field: str) -> None:
    """Not JSON, not a Twist, a string, NaN, an infinity, an unknown field: refused, the field named."""
    with pytest.raises(BridgeInputError) as raised:
        velocity_from_twist(payload)
    assert raised.value.message.startswith("not a geometry_msgs/Twist in JSON: ")
    assert f"{field}: " in raised.value.message, raised.value.message


@given(st.binary(max_size=64))
def test_arbitrary_bytes_are_a_velocity_or_a_bridge_input_error(payload: bytes) -> None:
    """Whatever bytes a client sends, the core answers with a bounded velocity or a BridgeInputError."""
    limits = TwistLimits()
    try:
        velocity = velocity_from_twist(payload, limits)
    except BridgeInputError as exc:
        assert exc.message
    else:
        assert abs(velocity.vx_m_s) <= limits.max_speed_m_s
        assert abs(velocity.yaw_rate_rad_s) <= limits.max_yaw_rate_rad_s


@given(st.floats(allow_nan=False, allow_infinity=False), st.floats(allow_nan=False, allow_infinity=False))
def test_a_finite_twist_is_clamped_to_the_limits(vx: float, yaw: float) -> None:
    """Any finite speed and yaw rate come out within ±0.5 m/s and ±1 rad/s, sign kept."""
    payload = json.dumps({"linear": {"x": vx}, "angular": {"z": yaw}}).encode()
    velocity = velocity_from_twist(payload, TwistLimits(0.5, 1.0))
    assert velocity.vx_m_s == max(-0.5, min(0.5, vx))
    assert velocity.yaw_rate_rad_s == max(-1.0, min(1.0, yaw))


BAD_ARGUMENTS = [
    (reset_request, b"[1, 2", "sim/reset: bad arguments: message"),
    (reset_request, b'{"seed": "one"}', "seed"),
    (reset_request, b'{"base_position_m": [0, 0]}', "base_position_m"),
    (reset_request, b'{"base_yaw_rad": NaN}', "base_yaw_rad"),
    (reset_request, b'{"sede": 1}', "sede"),
    (spawn_request, b'{"mass_kg": -1}', "mass_kg"),
    (spawn_request, b'{"mass_kg": 0}', "mass_kg"),
    (spawn_request, b'{"size_m": [0.2, 0.1]}', "size_m"),
    (spawn_request, b'{"position_m": "here"}', "position_m"),
]
"""(the service's request maker, payload, what its error must name)."""


@pytest.mark.parametrize(("request_for", "payload", "field"), BAD_ARGUMENTS)
def test_bad_sim_arguments_are_refused_naming_service_and_field(
    request_for: Callable[[bytes], SimControlRequest], payload: bytes, field: str
) -> None:
    """Bad JSON, wrong types, wrong lengths, NaN, a misspelt field, a non-positive mass: refused by name."""
    with pytest.raises(BridgeInputError) as raised:
        request_for(payload)
    service = "sim/reset" if request_for is reset_request else "sim/spawn_parcel"
    assert raised.value.message.startswith(f"{service}: bad arguments: "), raised.value.message
    assert field in raised.value.message, raised.value.message


@pytest.mark.parametrize("payload", [b'{"gait": "moonwalk"}', b"{}", b'{"gait": 3}', b"gait=trot"])
def test_a_bad_gait_is_refused_naming_the_service(payload: bytes) -> None:
    """An unknown gait, none, a number, not JSON: ``gait/set: bad arguments`` with the field."""
    with pytest.raises(BridgeInputError) as raised:
        gait_command(payload, 0)
    assert raised.value.message.startswith("gait/set: bad arguments: "), raised.value.message


def test_empty_arguments_are_the_defaults() -> None:
    """An empty payload is ``{}``: a reset to the spawn point, the default parcel."""
    assert reset_request(b"").op == "reset" and reset_request(b"  ").seed is None
    spawn = spawn_request(b"")
    assert (spawn.parcel_mass_kg, spawn.parcel_size_m) == (0.5, (0.2, 0.15, 0.1))
