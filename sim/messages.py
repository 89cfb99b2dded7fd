"""World readouts as the bus's message models (``schemas/state.py``); validated, so NaN never leaves the sim."""

from __future__ import annotations

from mulebot.schemas.state import BaseState, FootContact, FootContacts, JointState, ObjectPose, ObjectStates, SimClock
from mulebot.sim.contacts import ContactReadout
from mulebot.sim.readouts import BaseReadout, ClockReadout, JointReadout, ObjectReadout


def joint_state_message(readout: JointReadout) -> JointState:
    """``mulebot/<robot>/state/joints``."""
    return JointState(
        stamp_ns=readout.stamp_ns,
        position_rad=readout.position_rad,
        velocity_rad_s=readout.velocity_rad_s,
        effort_nm=readout.effort_nm,
    )


def base_state_message(readout: BaseReadout) -> BaseState:
    """``mulebot/<robot>/state/base``."""
    return BaseState(
        stamp_ns=readout.stamp_ns,
        position_m=readout.position_m,
        orientation_xyzw=readout.orientation_xyzw,
        linear_velocity_m_s=readout.linear_velocity_m_s,
        angular_velocity_rad_s=readout.angular_velocity_rad_s,
        linear_acceleration_m_s2=readout.linear_acceleration_m_s2,
        roll_rad=readout.roll_rad,
        pitch_rad=readout.pitch_rad,
        yaw_rad=readout.yaw_rad,
    )


def contacts_message(readout: ContactReadout) -> FootContacts:
    """``mulebot/<robot>/state/contacts``."""
    feet = {
        leg: FootContact(in_contact=f.in_contact, normal_force_n=f.normal_force_n) for leg, f in readout.feet.items()
    }
    return FootContacts(stamp_ns=readout.stamp_ns, feet=feet)


def clock_message(readout: ClockReadout, real_time_factor: float) -> SimClock:
    """``mulebot/<robot>/clock``."""
    return SimClock(stamp_ns=readout.stamp_ns, step=readout.step, real_time_factor=real_time_factor)


def objects_message(stamp_ns: int, objects: tuple[ObjectReadout, ...]) -> ObjectStates:
    """``mulebot/<robot>/state/objects``."""
    poses = {
        o.name: ObjectPose(size_m=o.size_m, position_m=o.position_m, orientation_xyzw=o.orientation_xyzw)
        for o in objects
    }
    return ObjectStates(stamp_ns=stamp_ns, objects=poses)
