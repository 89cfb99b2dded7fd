"""The FK service: the ``mulebot/fk`` query, and measured joint states to foot and tool frame states.

Core: :mod:`.frames` on :func:`mulebot.robot.kinematics.frames_in_base`; node: :mod:`.node`.
Run with ``python -m mulebot.services.fk`` or ``mulebot fk``.
"""
