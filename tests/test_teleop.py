"""The teleop's pure parts: terminal bytes to keys, keys and time to commands, the dead man's switch."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from mulebot.apps.live.keys import parse_keys
from mulebot.apps.live.teleop import GAIT_KEYS, TeleopConfig, TeleopCore, Velocity, measured_velocity, status_line
from mulebot.schemas.base import Pose
from mulebot.schemas.state import BaseState, xyzw_from_rpy
from tests.zenoh_fixtures import REPO, python_env

CONFIG = TeleopConfig(speed_m_s=0.2, speed_step_m_s=0.05, max_speed_m_s=0.3, yaw_rate_rad_s=0.6, deadman_s=0.5)


def test_arrows_letters_and_space_become_key_names() -> None:
    """Arrow escape sequences (normal and application mode), letters in either case and space are named."""
    keys, rest = parse_keys(b"\x1b[A\x1bOBW \x1b[C\x1b[Dq")
    assert keys == ["up", "down", "w", "space", "right", "left", "q"] and rest == b""


def test_a_sequence_cut_by_a_read_is_kept_for_the_next() -> None:
    """An escape sequence split across two reads is one key; a lone escape with nothing after is the escape key."""
    keys, rest = parse_keys(b"w\x1b[")
    assert keys == ["w"] and rest == b"\x1b["
    keys, rest = parse_keys(rest + b"A")
    assert keys == ["up"] and rest == b""
    assert parse_keys(b"\x1b", final=True) == (["escape"], b"")
    assert parse_keys(b"\x1b[1;5A") == ([], b"")  # ctrl-up: not an arrow we use, dropped whole


def test_drive_keys_set_their_own_axis() -> None:
    """Forward sets the speed, a turn key the yaw rate and keeps the speed; space stops both."""
    core = TeleopCore(CONFIG)
    assert core.on_key("w", 0.0).velocity == Velocity(0.2, 0.0)
    assert core.on_key("left", 0.1).velocity == Velocity(0.2, 0.6)
    assert core.on_key("d", 0.2).velocity == Velocity(0.2, -0.6)
    assert core.on_key("down", 0.3).velocity == Velocity(-0.2, -0.6)
    assert core.on_key("space", 0.4).velocity == Velocity() and not core.driving


def test_the_dead_mans_switch_stops_once_after_the_last_drive_key() -> None:
    """No drive key for deadman_s: one zero command, then silence; a key held (repeating) keeps it driving."""
    core = TeleopCore(CONFIG)
    core.on_key("w", 0.0)
    for t in (0.1, 0.2, 0.3, 0.4):  # the terminal's key repeat
        assert core.on_key("w", t).velocity == Velocity(0.2, 0.0)
        assert core.tick(t + 0.05).velocity in (None, Velocity(0.2, 0.0))
    assert core.tick(0.85).velocity == Velocity(0.2, 0.0)  # resent while held: 0.45 s since the last key
    assert core.tick(0.9).velocity == Velocity() and core.deadman_stops == 1
    assert core.tick(1.5).velocity is None and core.tick(10.0).velocity is None


def test_while_driving_the_command_is_resent_at_the_publish_rate() -> None:
    """Between keys the held command goes out again every 1/publish_rate_hz, so the gait's own timeout holds."""
    core = TeleopCore(TeleopConfig(deadman_s=5.0, publish_rate_hz=10.0))
    core.on_key("w", 0.0)
    sent = [t for t in (i / 100 for i in range(1, 100)) if core.tick(t).velocity is not None]
    assert 9 <= len(sent) <= 10


def test_gait_keys_pick_the_gait_and_do_not_drive() -> None:
    """``1`` … ``7`` name every gait in order; a gait key sends the gait and no velocity."""
    assert list(GAIT_KEYS.values()) == ["stand", "walk", "trot", "pace", "bound", "canter", "gallop"]
    core = TeleopCore(CONFIG)
    step = core.on_key("3", 0.0)
    assert step.gait == "trot" and step.velocity is None and not core.driving


def test_the_chosen_gait_goes_again_as_driving_starts() -> None:
    """A gait picked before the gait service was up is sent again with the first drive key after a stop."""
    core = TeleopCore(CONFIG)
    core.on_key("3", 0.0)
    assert core.on_key("w", 0.1).gait == "trot"
    assert core.on_key("w", 0.2).gait is None  # still driving: the velocity alone
    core.on_key("space", 0.3)
    assert core.on_key("a", 0.4).gait == "trot"
    assert "NO GAIT SERVICE" in status_line(core, None, gait_service_up=False)


def test_speed_keys_are_bounded_and_change_the_held_speed_keeping_its_sign() -> None:
    """``+`` stops at max_speed_m_s, ``-`` at zero; driving backwards, a faster speed stays backwards."""
    core = TeleopCore(CONFIG)
    core.on_key("s", 0.0)
    assert core.on_key("+", 0.1).velocity == Velocity(-0.25, 0.0)
    core.on_key("+", 0.2)
    core.on_key("+", 0.3)
    assert core.speed_m_s == pytest.approx(0.3)
    for _ in range(10):
        core.on_key("-", 0.4)
    assert core.speed_m_s == 0.0


def test_quit_keys_stop_then_quit() -> None:
    """``q``, Ctrl-C, Ctrl-D and Esc each send a zero velocity and ask to quit."""
    for key in ("q", "ctrl-c", "ctrl-d", "escape"):
        core = TeleopCore(CONFIG)
        core.on_key("w", 0.0)
        step = core.on_key(key, 0.1)
        assert step.quit and step.velocity == Velocity()


def test_measured_velocity_is_along_the_heading() -> None:
    """A base heading 90° left moving along world +y moves forward; the yaw rate is the gyro's z."""
    base = BaseState.build(
        stamp_ns=0,
        pose=Pose(position_m=(0.0, 0.0, 0.3), orientation_xyzw=xyzw_from_rpy(0.0, 0.0, math.pi / 2)),
        linear_velocity_m_s=(0.0, 0.25, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.1),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    )
    measured = measured_velocity(base)
    assert measured.vx_m_s == pytest.approx(0.25) and measured.yaw_rate_rad_s == pytest.approx(0.1)
    line = status_line(TeleopCore(CONFIG), measured)
    assert "measured vx +0.25 m/s" in line and "cmd vx +0.00" in line


def test_a_bad_config_is_refused() -> None:
    """A speed setting above the bound, or a non-positive timeout, is refused."""
    with pytest.raises(ValueError):
        TeleopConfig(speed_m_s=1.0, max_speed_m_s=0.5)
    with pytest.raises(ValueError):
        TeleopConfig(deadman_s=0.0)


def test_the_live_tools_are_bus_clients_that_never_load_the_sim_or_a_node() -> None:
    """Importing teleop and the bridge loads neither the sim core (nor pybullet) nor any service's node."""
    code = (
        "import sys, mulebot.apps.live.teleop_command, mulebot.apps.live.bridge; "
        "bad = [m for m in sys.modules if m.startswith('mulebot.sim') or m == 'pybullet' "
        "or (m.startswith('mulebot.services.') and m.endswith(('.node', '.__main__')))]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=python_env(), capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
