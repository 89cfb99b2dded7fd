"""The FK service: the ``mulebot/fk`` query, and measured joint states to foot and tool frame states.

Core: :mod:`services.fk.frames` on :func:`robot.kinematics.frames_in_base`; node: :mod:`services.fk.node`.
Run with ``python -m services.fk`` or ``mulebot fk``.
"""
