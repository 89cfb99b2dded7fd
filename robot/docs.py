"""docs/robot.md, rendered from the spec: the report's dimensions, our choices and their reasons.

Regenerate with ``python -m mulebot.robot.docs > docs/robot.md``; a test keeps the committed file in sync.
"""

from __future__ import annotations

import math
import sys

from mulebot.robot.names import ARMS, LEGS, arm_joints, foot_frame, gripper_joint, leg_joints, tool_frame
from mulebot.robot.spec import CHOICES, DEFAULT_SPEC, RobotSpec


def render(spec: RobotSpec = DEFAULT_SPEC) -> str:
    """The robot page as Markdown."""
    b, lg, a = spec.body, spec.leg, spec.arm
    lines = [
        "# The robot",
        "",
        "Generated from `robot/spec.py` by `python -m mulebot.robot.docs > docs/robot.md`. SI units, REP-103 frames",
        "(x forward, y left, z up); `base_link` at the body's centre. Every joint is a pitch joint about +y.",
        "",
        "## From the report (inches converted at 0.0254 m)",
        "",
        "| part | report | metres |",
        "|---|---|---|",
        f"| thigh, shank | 5 in, 3.5 in | {lg.thigh_length_m:.4f}, {lg.shank_length_m:.4f} |",
        f"| body | 10 x 7 in | {b.length_m:.4f} x {b.width_m:.4f} |",
        f"| arm links | 5, 5, 3.5 in | {a.upper_length_m:.4f}, {a.forearm_length_m:.4f}, {a.hand_length_m:.4f} |",
        f"| platform | 7 x 6 in | {b.platform_length_m:.4f} x {b.platform_width_m:.4f} |",
        "",
        "## Our choices where the report is silent",
        "",
        "| what | value | why |",
        "|---|---|---|",
        *(f"| {what} | {value} | {why} |" for what, value, why in CHOICES),
        "",
        f"Total mass: {spec.total_mass_kg:.3f} kg. Stand height of `base_link`: {spec.stand_height_m:.3f} m.",
        "",
        "## Names (the public contract)",
        "",
        "| limb | joints | frame | first joint in base (m) |",
        "|---|---|---|---|",
    ]
    for leg in LEGS:
        hip = ", ".join(f"{c:+.4f}" for c in spec.hip_in_base_m(leg))
        lines.append(f"| {leg} | {', '.join(leg_joints(leg))} | {foot_frame(leg)} | ({hip}) |")
    for arm in ARMS:
        shoulder = ", ".join(f"{c:+.4f}" for c in spec.shoulder_in_base_m(arm))
        joints = ", ".join((*arm_joints(arm), gripper_joint(arm)))
        lines.append(f"| {arm} arm | {joints} | {tool_frame(arm)} | ({shoulder}) |")
    limits = [
        ("hip", lg.hip_limit),
        ("knee", lg.knee_limit),
        ("shoulder", a.shoulder_limit),
        ("elbow", a.elbow_limit),
        ("wrist", a.wrist_limit),
    ]
    lines += ["", "## Joint limits", "", "| joint | range (deg) | effort (N·m) | speed (rad/s) |", "|---|---|---|---|"]
    lines += [
        f"| {n} | {math.degrees(j.lower):.0f} to {math.degrees(j.upper):.0f} | {j.effort:g} | {j.velocity:g} |"
        for n, j in limits
    ]
    g = a.gripper_limit
    lines.append(f"| gripper (prismatic) | {g.lower:g} to {g.upper:g} m | {g.effort:g} N | {g.velocity:g} m/s |")
    lines += [
        "",
        "Knee branches: `forward` (knee ≥ 0: the knee ahead of the hip-foot line when the foot is below",
        "the hip, as in the report's stance) and `backward`. Elbow branches: `up` (elbow ≥ 0) and `down`.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(render())
