"""``mulebot deliver``: the delivery mission run in one process on the pybullet core, with the mission's
state machine (:mod:`mulebot.services.mission`) and the arm and gait cores. See ``docs/arms.md``."""
