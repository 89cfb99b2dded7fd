"""The IK service: ``mulebot/ik/leg``, ``mulebot/ik/arm`` (and ``/batch``) queries, and foot targets to leg joints.

Core: :mod:`services.ik.solve` (queries) and :mod:`services.ik.stream` (the foot-target stream), both on
:mod:`robot.kinematics`; node: :mod:`services.ik.node`. Run with ``python -m services.ik`` or ``mulebot ik``.
"""
