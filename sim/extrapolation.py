"""A streamed joint command caught up with the sim (pure): its positions moved along its velocities from the
command's stamp to now.

A trajectory streamed as position samples with their velocities (``JointCommand.velocity_rad_s``) arrives a
little after the sim time it was computed for; the sim applies ``p + v (now − stamp)``, the elapsed time
clipped to [0, :data:`mulebot.sim.world.CARRY_S`], and then carries the target on along ``v`` at each physics
step until the next sample (:meth:`mulebot.sim.world.SimWorld.set_joint_targets`). A command stamped after now
(an arm command from before a reset) is applied as it is; the sim node drops such a leg command on arrival.
"""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.sim.world import CARRY_S


def caught_up(
    positions: Mapping[str, float], velocities: Mapping[str, float] | None, stamp_ns: int, now_ns: int
) -> dict[str, float]:
    """The command's positions at ``now_ns`` along its velocities (joints without one hold)."""
    elapsed_s = min(max(now_ns - stamp_ns, 0) / 1e9, CARRY_S)
    speeds = velocities or {}
    return {name: p + speeds.get(name, 0.0) * elapsed_s for name, p in positions.items()}
