"""The pybullet world core (no Zenoh): stand, contacts, determinism, typed errors, watchdog, terrains, stow;
and the sim's pure helpers (watchdog, contact sums, rate limiter, real-time factor)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from mulebot.errors import ConfigError, JointLimitError, NonFiniteInputError, UnknownNameError
from mulebot.robot.kinematics import arm_limb
from mulebot.robot.limb import PlanarLimb
from mulebot.robot.names import ARMS, GRIPPER_JOINTS, LEG_JOINTS, LEGS, ArmName, LegName, arm_joints, gripper_joint
from mulebot.robot.pose import STOWED_ARM_RAD, initial_targets, safe_stand_targets, stand_leg_targets
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.sim.contacts import FootReadout, foot_contacts
from mulebot.sim.rate import RateLimiter, RealTimeFactor
from mulebot.sim.watchdog import COMMAND_TIMEOUT_NS, CommandWatchdog
from mulebot.sim.world import GRAVITY_M_S2, HOLD_RAMP_NS, SimWorld
from tests.fake_clock import FakeClock

pytestmark = pytest.mark.sim

WEIGHT_N = DEFAULT_SPEC.total_mass_kg * GRAVITY_M_S2


@pytest.fixture
def world() -> Iterator[SimWorld]:
    with SimWorld() as w:
        yield w


def test_stands_at_nominal_height_for_5_s(world: SimWorld) -> None:
    """Holding the stand, the base stays within 5 mm of the stand height and level for 5 s of sim time."""
    worst_height_m = worst_tilt_rad = 0.0
    for _ in range(50):
        world.step(100)
        base = world.base_state()
        worst_height_m = max(worst_height_m, abs(base.position_m[2] - DEFAULT_SPEC.stand_height_m))
        worst_tilt_rad = max(worst_tilt_rad, abs(base.roll_rad), abs(base.pitch_rad))
    assert world.time_ns == 5_000_000_000
    assert world.step_count == 5000
    assert worst_height_m <= 0.005
    assert worst_tilt_rad <= 0.01
    joints = world.joint_state()
    for name, target in stand_leg_targets().items():
        assert joints.position_rad[name] == pytest.approx(target, abs=0.01)


def test_four_feet_carry_the_weight(world: SimWorld) -> None:
    """After settling, all four feet touch and their normal forces sum to the robot's weight within 5 %."""
    world.step(500)
    contacts = world.foot_contacts()
    assert set(contacts.feet) == set(LEGS)
    assert all(foot.in_contact for foot in contacts.feet.values())
    assert all(foot.normal_force_n > 0.1 * WEIGHT_N for foot in contacts.feet.values())
    assert contacts.total_normal_force_n == pytest.approx(WEIGHT_N, rel=0.05)
    assert contacts.stamp_ns == world.time_ns


def test_imu_reads_gravity_at_rest_and_the_yaw_it_was_given() -> None:
    """At rest the accelerometer reads +g on base z and the gyro zero; a reset yaw shows in the readout."""
    with SimWorld() as w:
        w.reset(base_yaw_rad=1.0)
        w.step(500)
        base = w.base_state()
    assert base.yaw_rad == pytest.approx(1.0, abs=1e-3)
    assert base.linear_acceleration_m_s2 == pytest.approx((0.0, 0.0, GRAVITY_M_S2), abs=0.05)
    assert base.angular_velocity_rad_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)


def test_gyro_reads_the_angular_velocity_in_the_base_frame() -> None:
    """A yawed base spun about world x reads that spin rotated into its own frame: Rz(yaw)ᵀ ω."""
    yaw_rad, spin_rad_s = 1.0, 0.3
    with SimWorld() as w:
        w.reset(base_yaw_rad=yaw_rad)
        w.pybullet.resetBaseVelocity(w.robot.body_id, (0.0, 0.0, 0.0), (spin_rad_s, 0.0, 0.0), physicsClientId=w.client)
        base = w.base_state()
    expected = (spin_rad_s * math.cos(yaw_rad), -spin_rad_s * math.sin(yaw_rad), 0.0)
    assert base.angular_velocity_rad_s == pytest.approx(expected, abs=1e-12)


def _drive(world: SimWorld, steps: int) -> list[object]:
    """Command a 2 Hz crouch-and-rise and a gripper squeeze; return every 10th step's full state."""
    states: list[object] = []
    for i in range(steps):
        phase = math.sin(2.0 * math.pi * 2.0 * world.time_ns * 1e-9)
        targets = stand_leg_targets(foot_z_in_base_m=DEFAULT_SPEC.stance.foot_z_in_base_m + 0.02 * phase)
        targets[gripper_joint("left")] = 0.01 * (1.0 + phase)
        world.set_joint_targets(targets)
        world.step()
        if i % 10 == 0:
            states.append(world.state())
    return states


def test_lockstep_is_deterministic_and_reset_replays() -> None:
    """Two worlds with the same seed and commands give bit-identical states; a reset world replays them too."""
    with SimWorld(terrain="rough:0.02", seed=3) as a, SimWorld(terrain="rough:0.02", seed=3) as b:
        first = _drive(a, 600)
        assert first == _drive(b, 600)
        a.reset()
        assert _drive(a, 600) == first
    assert first[0] != first[-1]


def test_bad_targets_raise_typed_errors_and_change_nothing(world: SimWorld) -> None:
    """Unknown names, NaN and out-of-limit targets raise typed errors; no target is applied then."""
    before = world.targets
    with pytest.raises(UnknownNameError) as unknown:
        world.set_joint_targets({"left_front_hip": 0.1, "left_front_elbow": 0.0})
    assert unknown.value.details["names"] == ["left_front_elbow"]
    with pytest.raises(NonFiniteInputError):
        world.set_joint_targets({"left_front_hip": float("nan")})
    with pytest.raises(JointLimitError) as limit:
        world.set_joint_targets({gripper_joint("right"): 0.05})
    assert limit.value.details["joint"] == gripper_joint("right")
    assert world.targets == before == initial_targets()


def test_watchdog_holds_the_stand_after_0_25_s_without_commands(world: SimWorld) -> None:
    """After 0.25 s without commands the legs blend to the stand and arms stow over 0.5 s; commands resume it."""
    events: list[tuple[bool, int]] = []
    world.on_watchdog = lambda holding, stamp_ns: events.append((holding, stamp_ns))
    crouch = stand_leg_targets(foot_z_in_base_m=-0.14)
    reach = dict(zip(arm_joints("left"), (0.3, 0.2, 0.1), strict=True)) | {gripper_joint("left"): 0.02}
    world.set_joint_targets(crouch | reach)
    world.step(250)
    assert not world.holding_stand
    assert world.targets[LEG_JOINTS[0]] == crouch[LEG_JOINTS[0]]
    world.step(1)
    assert world.holding_stand
    assert events == [(True, 250_000_000)]
    assert world.targets[LEG_JOINTS[0]] == crouch[LEG_JOINTS[0]]  # blending starts from the last targets
    world.step(HOLD_RAMP_NS // world.dt_ns)
    assert {n: world.targets[n] for n in safe_stand_targets()} == safe_stand_targets()
    assert world.targets[gripper_joint("left")] == 0.02  # the grip is kept
    world.step(300)
    assert events == [(True, 250_000_000)]  # logged once
    joints = world.joint_state()
    for name, target in safe_stand_targets().items():
        assert joints.position_rad[name] == pytest.approx(target, abs=0.02)
    world.set_joint_targets(crouch)
    assert not world.holding_stand
    assert events[-1] == (False, world.time_ns)
    assert world.targets[LEG_JOINTS[0]] == crouch[LEG_JOINTS[0]]


# Base x on each terrain's feature: on the ramp; rear feet on step 1 and front feet on step 2, each 5 cm
# past its riser (the knees point forward, so a foot just behind a riser would put its shank through it);
# on the noise of the heightfield.
TERRAIN_SPOTS = [("flat", 0.0), ("slope:10", 1.5), ("steps:0.05", 0.55), ("rough:0.02", 1.0)]


@pytest.mark.parametrize(("terrain", "base_x_m"), TERRAIN_SPOTS)
def test_every_terrain_builds_and_the_robot_settles_on_it(terrain: str, base_x_m: float) -> None:
    """Put down on the terrain's feature at the stand, the robot settles upright within 1 s with its feet down."""
    with SimWorld(terrain=terrain, seed=11) as w:
        feet_xy = [(base_x_m + x, y) for x, y, _ in map(DEFAULT_SPEC.hip_in_base_m, LEGS)]
        highest_m = max(w.ground_height_m(x, y) for x, y in feet_xy)
        w.reset(base_position_m=(base_x_m, 0.0, highest_m + DEFAULT_SPEC.stand_height_m))
        w.step(1000)
        base = w.base_state()
        contacts = w.foot_contacts()
        ground_m = w.ground_height_m(base.position_m[0], base.position_m[1])
    assert abs(base.roll_rad) < 0.3
    assert abs(base.pitch_rad) < 0.4
    assert base.position_m[2] - ground_m > 0.7 * DEFAULT_SPEC.stand_height_m
    assert abs(base.position_m[0] - base_x_m) < 0.1  # it tips onto the lower feet, not slides away
    assert math.hypot(*base.linear_velocity_m_s) < 0.01
    assert sum(foot.in_contact for foot in contacts.feet.values()) >= 3
    assert contacts.total_normal_force_n == pytest.approx(WEIGHT_N, rel=0.1)


def test_ground_height_follows_the_terrain_under_the_robot(world: SimWorld) -> None:
    """The ray cast ignores the robot standing over the point and finds each terrain's surface height."""
    assert world.ground_height_m(*DEFAULT_SPEC.hip_in_base_m("left_front")[:2]) == pytest.approx(0.0, abs=1e-9)
    with SimWorld(terrain="steps:0.05") as w:
        assert w.ground_height_m(0.7, 0.0) == pytest.approx(0.10, abs=1e-9)
    with SimWorld(terrain="slope:10") as w:
        assert w.ground_height_m(1.4, 0.0) == pytest.approx(math.tan(math.radians(10.0)), abs=1e-6)


def test_a_static_body_counts_as_ground_once_added(world: SimWorld) -> None:
    """Feet on a box added after the build count as contacts, and its top is the ground, after add_ground_body."""
    world.reset(base_position_m=(0.0, 0.0, 0.02 + DEFAULT_SPEC.stand_height_m))
    p, client = world.pybullet, world.client
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=(0.5, 0.5, 0.01), physicsClientId=client)
    box = p.createMultiBody(0, shape, basePosition=(0.0, 0.0, 0.01), physicsClientId=client)
    with pytest.raises(ConfigError, match="not terrain"):
        world.ground_height_m(0.3, 0.0)
    world.step(200)
    assert world.foot_contacts().total_normal_force_n == 0.0  # standing on the box, which is not ground yet
    world.add_ground_body(box)
    world.step(1)
    assert world.foot_contacts().total_normal_force_n == pytest.approx(WEIGHT_N, rel=0.05)
    assert world.ground_height_m(0.3, 0.0) == pytest.approx(0.02, abs=1e-9)
    world.reset()
    assert box not in world.terrain_bodies


def _arm_points_in_base_m(arm: ArmName) -> list[tuple[float, float, float]]:
    """Shoulder, elbow, wrist and tool of a stowed arm in the base frame, by our FK."""
    limb = arm_limb(arm)
    points = [limb.origin_in_base_m]
    for k in (1, 2, 3):
        partial = PlanarLimb(limb.name, limb.origin_in_base_m, limb.zero_direction, limb.lengths_m[:k])
        points.append(partial.forward(STOWED_ARM_RAD[:k])[0])
    return points


def test_stowed_arms_clear_the_ground_body_and_legs_by_fk_and_in_pybullet(world: SimWorld) -> None:
    """Stowed, each arm stays above the hips and body top and outboard of the legs (FK); no AABB overlaps (pybullet)."""
    spec = DEFAULT_SPEC
    half_width_m = 0.5 * spec.arm.link_width_m
    body_top_m = 0.5 * spec.body.height_m
    for arm in ARMS:
        points = _arm_points_in_base_m(arm)
        assert min(z for _, _, z in points[1:]) - half_width_m > body_top_m
        leg_plane_y_m = abs(spec.hip_in_base_m("left_front")[1]) + 0.5 * spec.leg.link_width_m
        assert all(abs(y) - half_width_m > leg_plane_y_m for _, y, _ in points)
    p, client, body = world.pybullet, world.client, world.robot.body_id
    world.step(200)
    names = {p.getJointInfo(body, i, physicsClientId=client)[12].decode(): i for i in range(p.getNumJoints(body))}
    arm_links = [i for n, i in names.items() if n.startswith(("left_arm", "right_arm")) and not n.endswith("tool")]
    leg_links = [i for n, i in names.items() if n.startswith(LEGS)]
    boxes = {i: p.getAABB(body, i, physicsClientId=client) for i in arm_links + leg_links}
    for a in arm_links:
        assert boxes[a][0][2] > 0.15  # well above the ground
        for leg in leg_links:
            (alo, ahi), (llo, lhi) = boxes[a], boxes[leg]
            assert any(ahi[k] < llo[k] or lhi[k] < alo[k] for k in range(3))


def test_grippers_start_open_and_follow_their_targets(world: SimWorld) -> None:
    """Both gripper pads start at 0 m and close to a commanded 0.03 m within 1 s."""
    assert all(world.joint_state().position_rad[g] == 0.0 for g in GRIPPER_JOINTS)
    world.set_joint_targets(dict.fromkeys(GRIPPER_JOINTS, 0.03))
    world.step(1000)
    positions = world.joint_state().position_rad
    assert all(positions[g] == pytest.approx(0.03, abs=1e-3) for g in GRIPPER_JOINTS)


# --- the pure helpers: watchdog, contact sums, rate limiter, real-time factor --------------------------


def test_watchdog_arms_on_the_first_command_trips_once_and_clears() -> None:
    """Silent before any command; trips once 0.25 s after the last command; a command clears it."""
    dog = CommandWatchdog()
    assert not dog.check(10 * COMMAND_TIMEOUT_NS)
    dog.command(1_000)
    assert not dog.check(1_000 + COMMAND_TIMEOUT_NS - 1)
    assert dog.check(1_000 + COMMAND_TIMEOUT_NS)
    assert dog.holding
    assert not dog.check(1_000 + 2 * COMMAND_TIMEOUT_NS)
    assert dog.command(5 * COMMAND_TIMEOUT_NS) is True
    assert not dog.holding
    assert dog.command(5 * COMMAND_TIMEOUT_NS + 1) is False


def test_foot_contacts_count_only_feet_on_terrain() -> None:
    """Points of a knee on the ground or a foot on a parcel are ignored; forces of a foot's points add up."""
    feet: dict[int, LegName] = {3: "left_front", 6: "right_front", 9: "right_rear", 12: "left_rear"}
    ground, parcel = 0, 5

    def point(link: int, body: int, distance_m: float, force_n: float) -> tuple[object, ...]:
        return (0, 1, body, link, -1, (0, 0, 0), (0, 0, 0), (0, 0, 1), distance_m, force_n)

    points = [point(3, ground, -1e-5, 2.0), point(3, ground, -1e-5, 1.5), point(2, ground, -1e-3, 9.0)]
    points += [point(6, parcel, -1e-3, 4.0), point(9, ground, 1e-3, 0.0)]
    contacts = foot_contacts(7, points, feet, frozenset({ground}))
    assert contacts.stamp_ns == 7
    assert contacts.feet["left_front"] == FootReadout(True, 3.5)
    assert contacts.feet["right_front"] == FootReadout(False, 0.0)
    assert contacts.feet["right_rear"] == FootReadout(False, 0.0)  # within the margin, not touching
    assert contacts.total_normal_force_n == 3.5


def test_rate_limiter_keeps_an_absolute_schedule_and_reports_lateness() -> None:
    """Work time is subtracted from each sleep (no drift); a tick over a period late re-anchors and counts."""
    clock = FakeClock()
    rate = RateLimiter(4_000_000, clock_ns=clock.monotonic_ns, sleep_s=clock.sleep)
    for work_ns in (1_000_000, 3_000_000, 0):
        clock.now_ns += work_ns
        rate.sleep()
    assert clock.now_ns == 12_000_000  # three ticks of 4 ms, whatever the work took
    assert clock.slept_s == pytest.approx([0.003, 0.001, 0.004])
    clock.now_ns += 9_000_000  # more than a period late
    rate.sleep()
    assert rate.slack_ns == -5_000_000
    assert rate.late_ticks == 1
    clock.now_ns += 1_000_000
    rate.sleep()
    assert clock.now_ns == 25_000_000  # re-anchored: the next tick is a period after the late one


def test_real_time_factor_over_the_window() -> None:
    """Sim time over wall time in the last second; 0 until wall time has passed; cleared on reset."""
    factor = RealTimeFactor()
    assert factor.update(0, 0) == 0.0
    assert factor.update(500_000_000, 1_000_000_000) == pytest.approx(2.0)
    for k in range(1, 40):
        value = factor.update(500_000_000 + k * 100_000_000, 1_000_000_000 + k * 100_000_000)
    assert value == pytest.approx(1.0)
    factor.clear()
    assert factor.update(10**10, 0) == 0.0
