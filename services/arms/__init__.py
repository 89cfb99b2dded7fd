"""The arms: trajectory and grasp planning (pure), and the arm-control node that turns tool goals into joint commands.

Pure cores: :mod:`services.arms.limits` (joint bounds), :mod:`services.arms.trajectory` (time-scaled moves),
:mod:`services.arms.grasp` (clamp geometry) and :mod:`services.arms.transfer` (pick-and-place plans).
The node is :mod:`services.arms.node` (``python -m services.arms``). See ``docs/arms.md``.
"""
