"""The CPU priority a service process takes at start (``mulebot.bus.priority``): the control loop's processes
run under the real-time policy where the system grants it, refused they keep the normal one and say why, and
the sim's loop gives it up while it runs free.

Each case takes the priority in a child process (taking it here would change the test runner's own), with
``MULEBOT_REALTIME_PRIORITY`` set for the case: the suite turns the policy off for the services it starts
(``tests/conftest.py``). Granting needs ``CAP_SYS_NICE``: the cases that expect a grant run as root, and the
refusal is a root child that has given up root (``os.setuid`` to nobody, which drops every capability) before
it asks."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import zenoh

from mulebot.bus import query_json
from mulebot.bus.priority import REALTIME_PRIORITY_ENV
from mulebot.schemas.registry import SIM_CONTROL, key_for
from mulebot.schemas.sim import SimControlReply
from tests.zenoh_fixtures import REPO, TokenWatch, client_session, poll_until, python_env, service_process

ROOT = os.geteuid() == 0
NOBODY = 65534
WAIT_S = 20.0
ROBOT = "prio"
TAKE = """
import json, os, sys
from mulebot.bus.priority import take_priority
from mulebot.schemas.catalog import SERVICE_BY_NAME
if sys.argv[2] == "unprivileged" and os.geteuid() == 0:
    os.setuid(int(sys.argv[3]))
taken = take_priority(SERVICE_BY_NAME[sys.argv[1]])
print(json.dumps({"granted": taken.granted, "refused": taken.refused, "policy": taken.policy,
                  "niceness": taken.niceness, "scheduler": os.sched_getscheduler(0), "nice": os.nice(0)}))
"""


def _take(service: str, privileged: bool, turned_off: bool = False) -> dict[str, object]:
    mode = "privileged" if privileged else "unprivileged"
    env = {**python_env(), REALTIME_PRIORITY_ENV: "0" if turned_off else "1"}
    done = subprocess.run([sys.executable, "-c", TAKE, service, mode, str(NOBODY)], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=WAIT_S, check=True)  # fmt: skip
    result: dict[str, object] = json.loads(done.stdout)
    return result


@pytest.mark.skipif(not ROOT, reason="granting the real-time policy needs CAP_SYS_NICE")
@pytest.mark.parametrize("service", ["sim", "gait", "ik"])
def test_the_control_loop_runs_under_the_real_time_policy_where_granted(service: str) -> None:
    taken = _take(service, privileged=True)
    assert taken["granted"] is True and taken["policy"] == "fifo" and taken["scheduler"] == os.SCHED_FIFO


def test_a_refused_real_time_policy_leaves_the_normal_one_and_says_why() -> None:
    """Without the privilege the gait keeps the normal policy, and the refusal names the system's error."""
    taken = _take("gait", privileged=False)
    assert taken["granted"] is False and taken["policy"] == "normal" and taken["scheduler"] == os.SCHED_OTHER
    assert "PermissionError" in str(taken["refused"])


def test_the_environment_turns_the_real_time_policy_off() -> None:
    """``MULEBOT_REALTIME_PRIORITY=0``: the gait asks for no real-time policy, and none is refused."""
    taken = _take("gait", privileged=True, turned_off=True)
    assert taken["granted"] is False and taken["refused"] == "" and taken["scheduler"] == os.SCHED_OTHER


@pytest.mark.parametrize("service", ["viz", "recorder"])
def test_an_observer_asks_for_no_real_time_policy_and_runs_nicer(service: str) -> None:
    taken = _take(service, privileged=True)
    assert taken["granted"] is False and taken["refused"] == "" and taken["scheduler"] == os.SCHED_OTHER
    assert taken["niceness"] == taken["nice"] == 10


def _normal_threads(pid: int) -> int:
    """How many of the process's threads run under the normal policy."""
    normal = 0
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            normal += os.sched_getscheduler(int(tid)) == os.SCHED_OTHER
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
    return normal


@pytest.mark.integration
@pytest.mark.sim
@pytest.mark.skipif(not ROOT, reason="granting the real-time policy needs CAP_SYS_NICE")
def test_the_sim_loop_gives_up_the_real_time_policy_while_it_runs_free(
    router: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The sim service in real time, then switched to the free mode, where its loop runs as fast as it can:
    the loop turns to the normal policy, one thread more under it than before (a library's thread started at
    import, before the policy was taken, may run under it all along); back in real time, it takes the
    real-time policy again."""
    monkeypatch.setenv(REALTIME_PRIORITY_ENV, "1")  # the suite's services run without it (tests/conftest.py)
    with client_session(router, wait_s=WAIT_S) as session:
        tokens = TokenWatch(session)
        with service_process("sim", router, tokens, ["--log-level", "warning"], robot=ROBOT) as process:
            _set_mode(session, "realtime")
            pacing = _normal_threads(process.pid)
            _set_mode(session, "free")
            assert poll_until(lambda: _normal_threads(process.pid) == pacing + 1, WAIT_S)
            _set_mode(session, "realtime")
            assert poll_until(lambda: _normal_threads(process.pid) == pacing, WAIT_S)
        tokens.close()


def _set_mode(session: zenoh.Session, mode: str) -> None:
    reply = query_json(session, key_for(SIM_CONTROL, robot=ROBOT), {"op": "set_mode", "mode": mode},
                       reply_model=SimControlReply)  # fmt: skip
    assert reply.ok and reply.mode == mode
