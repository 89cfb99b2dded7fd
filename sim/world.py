"""The pybullet world of one mulebot: terrain, robot, position-controlled joints, readouts. No Zenoh, no clock.

Physics: 1 kHz by default (``physics_hz``), a fixed time step, gravity -9.81 m/s² on z, Bullet's default
50 solver iterations, deterministic overlapping pairs, a contact breaking threshold of 0.2 m
(:data:`CONTACT_BREAKING_THRESHOLD_M`). The world advances only in :meth:`SimWorld.step`,
so a caller that steps it in lock-step with the same commands gets bit-identical states (the seed only
picks a rough terrain's noise; the physics has no randomness). :meth:`SimWorld.reset` rebuilds the whole
world, so a reset world replays exactly like a new one.

Joints: every actuated joint (8 leg, 6 arm, 2 gripper) is under pybullet POSITION_CONTROL with force =
its effort limit from the spec, ``velocityGain`` 1.0 and ``positionGain`` 0.5 for the arms and grippers, 0.3
for the legs (pybullet's motor gains: the motor's velocity target grows with positionGain times the position
error per time step, so the joint is a stiff servo up to its force limit). The legs are softer so that a
landing foot gives instead of bouncing off the ground. :class:`PhysicsConfig` changes the gains.

Friction: lateral μ = 1.0 for the feet (:data:`.robot_body.FOOT_LATERAL_FRICTION`, with Bullet's
friction anchors) and every terrain body (:data:`.terrain_bodies.GROUND_LATERAL_FRICTION`); Bullet
multiplies the two: μ = 1.0 foot on ground. Other links keep pybullet's 0.5.

Watchdog: once commanded, if no :meth:`SimWorld.set_joint_targets` call comes for 0.25 s of sim time,
the legs go to the stand and the arms to the stow pose (grippers keep their target), blended from the last
targets over :data:`HOLD_RAMP_NS` with a smoothstep (a jump would make the robot hop); ``on_watchdog`` is
called with ``(True, stamp_ns)`` then and ``(False, stamp_ns)`` when commands resume (default: a line
on the ``mulebot.sim.world`` logger).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import ModuleType
from typing import Final

from mulebot.errors import ConfigError, JointLimitError, NonFiniteInputError, UnknownNameError
from mulebot.robot.names import ALL_JOINTS, LEG_JOINTS
from mulebot.robot.pose import initial_targets, safe_stand_targets
from mulebot.robot.rotations import Vec3
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.sim.contacts import ContactReadout, foot_contacts
from mulebot.sim.pybullet_quiet import import_pybullet
from mulebot.sim.readouts import (
    BaseReadout,
    BaseSample,
    ClockReadout,
    JointReadout,
    ObjectReadout,
    SimState,
    base_readout,
)
from mulebot.sim.robot_body import RobotBody, load_robot
from mulebot.sim.terrain_bodies import build_terrain
from mulebot.sim.watchdog import COMMAND_TIMEOUT_NS, CommandWatchdog
from mulebot.terrain import Terrain, parse_terrain

GRAVITY_M_S2: Final = 9.81
DEFAULT_PHYSICS_HZ: Final = 1000
POSITION_GAIN: Final = 0.5
"""pybullet's positionGain for the arm and gripper joints."""
LEG_POSITION_GAIN: Final = 0.3
"""pybullet's positionGain for the leg joints: softer than the arms', so a landing foot gives (see the module)."""
VELOCITY_GAIN: Final = 1.0
NS_PER_S: Final = 1_000_000_000
HOLD_RAMP_NS: Final = 500_000_000
"""How long the watchdog takes to blend the last targets into the safe stand, ns of sim time."""
CARRY_S: Final = 0.05
"""The longest a joint target is carried along its command's velocity after the command (a late next sample
costs a short straight line, a lost stream only this much)."""
HOLD_RAMP_EVERY_STEPS: Final = 10
"""The blend's targets are refreshed every this many physics steps (100 Hz at 1 kHz)."""
RAY_TOP_M: Final = 100.0
CONTACT_BREAKING_THRESHOLD_M: Final = 0.2
"""Bullet drops a contact point whose two ends drift further apart than this (its default is 0.02 m). With
the feet's friction anchors (``mulebot.sim.robot_body``) the anchored ends stay where the foot first touched, and a
stance foot rolls and creeps about that far in a long stance: at the default Bullet drops the point for a
physics step while the foot still presses into the ground, and the foot carries no load in that step. A lifted
foot's point then lives on at a positive distance and carries no load; the contact flags need a distance <= 0
or a force (``mulebot.sim.contacts``)."""
STATIC_COLLISION_GROUP: Final = 2
"""Bullet's StaticFilter: pybullet puts every mass-0 body (all terrain) in it, and the robot's links not."""

WatchdogCallback = Callable[[bool, int], None]
"""Called with (holding, stamp_ns): True when the watchdog takes over, False when commands resume."""
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PhysicsConfig:
    """The world's fixed physics and control: the physics rate (Hz; it must divide 1e9 so that sim time is an exact
    integer of nanoseconds), the robot, pybullet's motor gains (arms and grippers, legs, velocity) and the
    watchdog's command timeout (ns of sim time)."""

    physics_hz: int = DEFAULT_PHYSICS_HZ
    spec: RobotSpec = DEFAULT_SPEC
    position_gain: float = POSITION_GAIN
    leg_position_gain: float = LEG_POSITION_GAIN
    velocity_gain: float = VELOCITY_GAIN
    command_timeout_ns: int = COMMAND_TIMEOUT_NS

    def __post_init__(self) -> None:
        hz = self.physics_hz
        if not 1 <= hz <= NS_PER_S or NS_PER_S % hz:
            raise ConfigError(f"physics_hz must divide 1e9 (e.g. 1000), got {hz}", physics_hz=hz)


class SimWorld:
    """One simulated robot on a terrain; see the module docstring for physics, gains, friction and watchdog.

    ``terrain`` is a :class:`mulebot.terrain.Terrain` or a ``--terrain`` string (``"flat"``, ``"slope:10"``,
    ...); ``physics`` the rate, robot, gains and watchdog timeout.
    """

    def __init__(
        self,
        terrain: Terrain | str = "flat",
        seed: int = 0,
        gui: bool = False,
        physics: PhysicsConfig = PhysicsConfig(),
        on_watchdog: WatchdogCallback | None = None,
    ) -> None:
        self.terrain = parse_terrain(terrain) if isinstance(terrain, str) else terrain
        self.seed = seed
        self.spec = physics.spec
        self.physics_hz = physics.physics_hz
        self.dt_ns = NS_PER_S // physics.physics_hz
        self.dt_s = self.dt_ns / NS_PER_S
        leg_gain, gain = physics.leg_position_gain, physics.position_gain
        self.position_gains = {n: leg_gain if n in LEG_JOINTS else gain for n in ALL_JOINTS}
        self.velocity_gain = physics.velocity_gain
        self.on_watchdog = self._log_watchdog if on_watchdog is None else on_watchdog
        self._watchdog = CommandWatchdog(physics.command_timeout_ns)
        self._p: ModuleType = import_pybullet()
        self._client: int = self._p.connect(self._p.GUI if gui else self._p.DIRECT)
        self._steps = 0
        self._targets: dict[str, float] = {}
        self._previous_velocity: Vec3 = (0.0, 0.0, 0.0)
        self.robot: RobotBody
        self.terrain_bodies: frozenset[int]
        self.reset()

    # --- lifecycle -------------------------------------------------------------------------------------

    def reset(
        self, base_position_m: Vec3 | None = None, base_yaw_rad: float | None = None, seed: int | None = None
    ) -> None:
        """Rebuild the world: terrain, robot at the stand, targets at the stand, time and watchdog at zero.

        ``base_position_m`` is the base origin in the world (default: over the origin at the stand height);
        ``base_yaw_rad`` its yaw (default 0); ``seed`` replaces the world's seed (a rough terrain's noise).
        """
        position = (0.0, 0.0, self.spec.stand_height_m) if base_position_m is None else tuple(base_position_m)
        yaw = 0.0 if base_yaw_rad is None else base_yaw_rad
        if len(position) != 3 or not all(math.isfinite(c) for c in (*position, yaw)):
            raise NonFiniteInputError("reset: the base position must be 3 finite numbers and the yaw finite")
        if seed is not None:
            self.seed = seed
        p, client = self._p, self._client
        p.resetSimulation(physicsClientId=client)
        p.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=client)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt_s,
            deterministicOverlappingPairs=1,
            numSubSteps=0,
            contactBreakingThreshold=CONTACT_BREAKING_THRESHOLD_M,
            physicsClientId=client,
        )
        self.terrain_bodies = frozenset(build_terrain(p, client, self.terrain, self.seed))
        orientation = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
        x, y, z = position
        self.robot = load_robot(p, client, self.spec, (x, y, z), orientation)
        self._targets = initial_targets(self.spec)
        for name, value in self._targets.items():
            p.resetJointState(self.robot.body_id, self.robot.joint_index[name], value, physicsClientId=client)
        self._send_targets()
        self._steps = 0
        self._previous_velocity = (0.0, 0.0, 0.0)
        self._watchdog.reset()
        self._ramp: tuple[int, dict[str, float], dict[str, float]] | None = None  # (start ns, from, to)
        self._carry: dict[str, tuple[float, int]] = {}  # joint -> (velocity, steps left)
        self._objects: dict[str, tuple[int, Vec3]] = {}  # name -> (body id, box size m); a reset removes them

    def close(self) -> None:
        """Disconnect from pybullet; the world cannot be used afterwards."""
        if self._client >= 0:
            self._p.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- commands and stepping -------------------------------------------------------------------------

    def set_joint_targets(
        self, targets_rad: Mapping[str, float], velocities_rad_s: Mapping[str, float] | None = None
    ) -> None:
        """Set position targets (rad; grippers m) for any subset of joints; the others keep theirs.

        ``velocities_rad_s`` (for some of those joints) carries their targets on at each physics step along
        that velocity, for at most :data:`CARRY_S` of sim time or until the joint's next target: a trajectory
        streamed slower than the physics is followed as a line between samples, not as a staircase.

        Raises :class:`UnknownNameError` for a name outside ``mulebot.robot.names.ALL_JOINTS``,
        :class:`NonFiniteInputError` for NaN or infinity, :class:`JointLimitError` for a target outside the
        joint's limits; nothing is applied then. A valid call also feeds the watchdog.
        """
        unknown = sorted(set(targets_rad) - set(self.robot.joint_index))
        if unknown:
            raise UnknownNameError(f"unknown joint names {unknown}", names=unknown, valid=list(ALL_JOINTS))
        for name, value in targets_rad.items():
            if not math.isfinite(value):
                raise NonFiniteInputError(f"joint target {name} = {value!r} is not finite", joint=name)
            low, high = self.robot.limits[name]
            if not low <= value <= high:
                raise JointLimitError(
                    f"joint target {name} = {value:.4f} is outside its limits [{low:.4f}, {high:.4f}]",
                    joint=name,
                    value_rad=value,
                    lower_rad=low,
                    upper_rad=high,
                    excess_rad=max(low - value, value - high),
                )
        self._ramp = None
        self._targets.update({name: float(value) for name, value in targets_rad.items()})
        for name in targets_rad:
            self._carry.pop(name, None)
        for name, velocity in (velocities_rad_s or {}).items():
            if name in targets_rad and velocity != 0.0 and math.isfinite(velocity):
                self._carry[name] = (float(velocity), max(1, round(CARRY_S / self.dt_s)))
        self._send_targets()
        if self._watchdog.command(self.time_ns):
            self.on_watchdog(False, self.time_ns)

    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` ≥ 1 fixed steps, checking the watchdog before each."""
        if n < 1:
            raise ConfigError(f"step count must be at least 1, got {n}", steps=n)
        p, client, body = self._p, self._client, self.robot.body_id
        for i in range(n):
            if self._watchdog.check(self._steps * self.dt_ns):
                self.hold_safe_stand()
                self.on_watchdog(True, self.time_ns)
            elif self._ramp is not None and self._steps % HOLD_RAMP_EVERY_STEPS == 0:
                self._advance_ramp()
            elif self._carry:
                self._advance_carry()
            if i == n - 1:  # the IMU's finite difference needs the velocity one step before the readout
                self._previous_velocity = p.getBaseVelocity(body, physicsClientId=client)[0]
            p.stepSimulation(physicsClientId=client)
            self._steps += 1

    def _log_watchdog(self, holding: bool, stamp_ns: int) -> None:
        if holding:
            silence_s = self._watchdog.timeout_ns / NS_PER_S
            _log.warning("no joint command for %.3f s at sim time %d ns: holding the stand", silence_s, stamp_ns)
        else:
            _log.info("joint commands resumed at sim time %d ns", stamp_ns)

    def hold_safe_stand(self) -> None:
        """Target the stand (legs) and the stow pose (arms), keeping the grippers' targets, as the watchdog does.

        The targets blend from where they are over :data:`HOLD_RAMP_NS`. It does not feed the watchdog; the
        next :meth:`set_joint_targets` ends the blend and applies on top of it.
        """
        goal = safe_stand_targets(self.spec)
        self._carry.clear()
        self._ramp = (self.time_ns, {name: self._targets[name] for name in goal}, goal)
        self._advance_ramp()

    def _advance_ramp(self) -> None:
        assert self._ramp is not None
        start_ns, source, goal = self._ramp
        s = min(1.0, (self.time_ns - start_ns) / HOLD_RAMP_NS)
        w = s * s * (3.0 - 2.0 * s)
        self._targets.update({name: source[name] + w * (goal[name] - source[name]) for name in goal})
        self._send_targets()
        if s >= 1.0:
            self._ramp = None

    def _advance_carry(self) -> None:
        """One physics step of the carried targets, each kept within its joint's limits."""
        names = list(self._carry)
        for name, (velocity, left) in list(self._carry.items()):
            low, high = self.robot.limits[name]
            self._targets[name] = min(high, max(low, self._targets[name] + velocity * self.dt_s))
            if left <= 1:
                del self._carry[name]
            else:
                self._carry[name] = (velocity, left - 1)
        self._send_targets(names)

    def _send_targets(self, names: list[str] | None = None) -> None:
        """Hand the targets (of ``names``, default every joint) to pybullet's motors."""
        names = list(self._targets) if names is None else names
        self._p.setJointMotorControlArray(
            self.robot.body_id,
            [self.robot.joint_index[n] for n in names],
            self._p.POSITION_CONTROL,
            targetPositions=[self._targets[n] for n in names],
            forces=[self.robot.max_force[n] for n in names],
            positionGains=[self.position_gains[n] for n in names],
            velocityGains=[self.velocity_gain] * len(names),
            physicsClientId=self._client,
        )

    # --- readouts --------------------------------------------------------------------------------------

    @property
    def pybullet(self) -> ModuleType:
        """The pybullet module, for introspection (debug lines, AABBs); pass ``physicsClientId=world.client``."""
        return self._p

    @property
    def client(self) -> int:
        """This world's pybullet physics client id."""
        return self._client

    @property
    def step_count(self) -> int:
        """Physics steps since the last reset."""
        return self._steps

    @property
    def time_ns(self) -> int:
        """Sim time since the last reset, ns (exact: steps × dt_ns)."""
        return self._steps * self.dt_ns

    @property
    def holding_stand(self) -> bool:
        """True while the watchdog holds the safe stand because commands stopped."""
        return self._watchdog.holding

    @property
    def targets(self) -> dict[str, float]:
        """A copy of every joint's current position target."""
        return dict(self._targets)

    def clock(self) -> ClockReadout:
        """Sim time and step count."""
        return ClockReadout(self.time_ns, self._steps)

    def joint_state(self) -> JointReadout:
        """Position, velocity and applied effort of every actuated joint, by URDF name."""
        names, indices = list(self.robot.joint_index), list(self.robot.joint_index.values())
        rows = self._p.getJointStates(self.robot.body_id, indices, physicsClientId=self._client)
        return JointReadout(
            stamp_ns=self.time_ns,
            position_rad={n: r[0] for n, r in zip(names, rows, strict=True)},
            velocity_rad_s={n: r[1] for n, r in zip(names, rows, strict=True)},
            effort_nm={n: r[3] for n, r in zip(names, rows, strict=True)},
        )

    def base_state(self) -> BaseReadout:
        """Pose and twist of base_link in the world, gyro and accelerometer readings in the base frame."""
        p, client, body = self._p, self._client, self.robot.body_id
        position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client)
        velocity, angular_velocity = p.getBaseVelocity(body, physicsClientId=client)
        now = BaseSample(self.time_ns, position, orientation, velocity, angular_velocity)
        return base_readout(now, self._previous_velocity, self.dt_s, (0.0, 0.0, -GRAVITY_M_S2))

    def foot_contacts(self) -> ContactReadout:
        """Contact flag and total normal force (N) of each foot with the terrain, from the last step."""
        points = self._p.getContactPoints(bodyA=self.robot.body_id, physicsClientId=self._client)
        return foot_contacts(self.time_ns, points, self.robot.foot_links, self.terrain_bodies)

    def add_ground_body(self, body_id: int) -> None:
        """Count a static body added after the build (a doorstep, a ramp) as terrain.

        Feet touching it then count in :meth:`foot_contacts`, and :meth:`ground_height_m` sees it. A
        :meth:`reset` rebuilds the world and forgets it.
        """
        self.terrain_bodies = self.terrain_bodies | {body_id}

    def ground_height_m(self, x_m: float, y_m: float) -> float:
        """Height (m) of the terrain's top surface at world (x, y), by a ray cast that sees only static bodies."""
        body, _link, _fraction, hit, _normal = self._p.rayTest(
            (x_m, y_m, RAY_TOP_M),
            (x_m, y_m, -RAY_TOP_M),
            collisionFilterMask=STATIC_COLLISION_GROUP,
            physicsClientId=self._client,
        )[0]
        if body not in self.terrain_bodies:
            why = "nothing" if body < 0 else f"static body {body}, not terrain (see add_ground_body)"
            raise ConfigError(f"no terrain under ({x_m}, {y_m}): the ray hit {why}", x_m=x_m, y_m=y_m, body=body)
        return float(hit[2])

    def track_object(self, name: str, body_id: int, size_m: Vec3) -> None:
        """Report a free body (e.g. a parcel from :mod:`.scene`) in :meth:`state` under ``name``."""
        if name in self._objects:
            raise ConfigError(f"an object named {name!r} is already tracked", name=name)
        self._objects[name] = (body_id, size_m)

    @property
    def tracked_objects(self) -> tuple[str, ...]:
        """Names of the tracked objects, in the order they were added."""
        return tuple(self._objects)

    def object_states(self) -> tuple[ObjectReadout, ...]:
        """Pose of every tracked object, in the world frame."""
        out = []
        for name, (body, size) in self._objects.items():
            position, orientation = self._p.getBasePositionAndOrientation(body, physicsClientId=self._client)
            out.append(ObjectReadout(name, size, tuple(position), tuple(orientation)))
        return tuple(out)

    def state(self) -> SimState:
        """Every readout at the current instant."""
        return SimState(self.clock(), self.joint_state(), self.base_state(), self.foot_contacts(), self.object_states())
