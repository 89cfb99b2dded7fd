"""The arms: trajectory and grasp planning (pure), and the arm-control node that turns tool goals into joint commands.

Pure cores: :mod:`.limits` (joint bounds), :mod:`.trajectory` (time-scaled moves),
:mod:`.grasp` (clamp geometry) and :mod:`.transfer` (pick-and-place plans).
The node is :mod:`.node` (``python -m mulebot.services.arms``). See ``docs/arms.md``.
"""
