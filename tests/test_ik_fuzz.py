"""Fuzz the IK service process with 10,000 generated payloads: each gets a reply or an error reply, never
silence; the service stays alive; its memory growth is printed."""

from __future__ import annotations

import json
import math
from collections import Counter
from typing import Any

import psutil
import pytest
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mulebot.robot.names import ARMS, LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.error_reply import ErrorReply
from mulebot.schemas.kinematics import IkArmReply, IkLegReply
from mulebot.schemas.registry import IK_ARM, IK_ARM_BATCH, IK_LEG, IK_LEG_BATCH
from tests.zenoh_fixtures import TokenWatch, service_process

pytestmark = pytest.mark.integration

ROBOT = "fuzz"
EXAMPLES = 10_000
REPLY_TIMEOUT_S = 60.0
KEYS = (IK_LEG, IK_LEG_BATCH, IK_ARM, IK_ARM_BATCH)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-0.5, 0.5),
    st.sampled_from([1e308, -1e308, 5e-324, 0.0, -0.0, 0.1016, 0.1038, -0.16]),
    st.integers(-(2**70), 2**70),
)
junk = st.one_of(st.none(), st.booleans(), st.text(max_size=8), numbers, st.lists(numbers, max_size=4))
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=12)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12,
)
vectors = st.one_of(st.lists(numbers, min_size=3, max_size=3), st.lists(junk, max_size=5), junk)
legs = st.one_of(st.sampled_from(LEGS), st.text(max_size=12), junk)
arms = st.one_of(st.sampled_from(ARMS), st.text(max_size=8), junk)
extras = st.dictionaries(st.sampled_from(["branch", "current", "pitch_rad", "speed", "leg", "arm"]), junk, max_size=2)


@st.composite
def near_valid(draw: st.DrawFn) -> tuple[str, dict[str, Any]]:
    """A request shaped like a real one for a random IK key, with wrong types, NaN, huge or unknown values."""
    key = draw(st.sampled_from(KEYS))
    limb = {"leg": draw(legs)} if "leg" in key else {"arm": draw(arms)}
    field = {IK_LEG: "foot", IK_LEG_BATCH: "feet", IK_ARM: "tool", IK_ARM_BATCH: "tools"}[key]
    value = draw(st.lists(vectors, min_size=0, max_size=4)) if "batch" in key else draw(vectors)
    return key, {**limb, field: value, **draw(extras)}


@st.composite
def in_plane_leg(draw: st.DrawFn) -> tuple[str, dict[str, Any]]:
    """A well-formed leg request in the leg's plane: solvable, unreachable or beyond a joint limit."""
    leg = draw(st.sampled_from(LEGS))
    y_m = DEFAULT_SPEC.hip_in_base_m(leg)[1]
    foot = [draw(st.floats(-0.6, 0.6)), y_m, draw(st.floats(-0.6, 0.3))]
    return IK_LEG, {"leg": leg, "foot": foot, **draw(st.sampled_from([{}, {"branch": "backward"}]))}


def _dumps(request: dict[str, Any]) -> bytes:
    return json.dumps(request).encode()  # NaN and inf become the JSON tokens NaN, Infinity


payloads = st.one_of(
    st.tuples(st.sampled_from(KEYS), st.binary(max_size=200)),
    st.tuples(st.sampled_from(KEYS), json_values.map(lambda v: json.dumps(v).encode())),
    near_valid().map(lambda kv: (kv[0], _dumps(kv[1]))),
    in_plane_leg().map(lambda kv: (kv[0], _dumps(kv[1]))),
)


def _answer(session: zenoh.Session, key: str, payload: bytes) -> str:
    """The code of the single reply to ``payload`` on ``key``: "ok" or the error reply's code."""
    replies = list(session.get(key, payload=payload, timeout=REPLY_TIMEOUT_S))
    assert len(replies) == 1, f"{len(replies)} replies to {payload!r} on {key}"
    reply = replies[0]
    if reply.ok is None:
        assert reply.err is not None
        return ErrorReply.model_validate_json(reply.err.payload.to_bytes()).error
    body = reply.ok.payload.to_bytes()
    if key == IK_LEG:
        assert IkLegReply.model_validate_json(body).residual_m < 1e-9
    elif key == IK_ARM:
        assert math.isfinite(IkArmReply.model_validate_json(body).residual_m)
    return "ok"


def test_ik_survives_ten_thousand_fuzzed_payloads(router: str, tokens: TokenWatch, zenoh_client: zenoh.Session) -> None:
    """10,000 random, JSON and near-valid payloads each get one reply or error reply; the service lives on."""
    codes: Counter[str] = Counter()
    with service_process("ik", router, tokens, extra=("--log-level", "error"), robot=ROBOT) as ik:
        process = psutil.Process(ik.pid)
        rss_before = process.memory_info().rss

        @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(payloads)
        def fuzz(case: tuple[str, bytes]) -> None:
            codes[_answer(zenoh_client, *case)] += 1

        fuzz()
        rss_after = process.memory_info().rss
        assert ik.poll() is None
        assert _answer(zenoh_client, IK_LEG, b'{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]}') == "ok"
    assert sum(codes.values()) == EXAMPLES
    assert all(codes[c] for c in ("ok", "invalid_json", "invalid_request", "unreachable", "out_of_plane"))
    growth_mib = (rss_after - rss_before) / 2**20
    print(f"\nIK fuzz: {EXAMPLES} payloads, replies by code {dict(codes.most_common())}")
    print(
        f"IK RSS before {rss_before / 2**20:.1f} MiB, after {rss_after / 2**20:.1f} MiB, growth {growth_mib:+.1f} MiB"
    )
