"""The IK service: ``mulebot/ik/leg``, ``mulebot/ik/arm`` (and ``/batch``) queries, and foot targets to leg joints.

Core: :mod:`.solve` (queries) and :mod:`.stream` (the foot-target stream), both on
:mod:`mulebot.robot.kinematics`; node: :mod:`.node`. Run with ``python -m mulebot.services.ik`` or
``mulebot ik``.
"""
