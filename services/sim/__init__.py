"""The simulator service: the node that puts the pybullet core (:mod:`mulebot.sim`) on Zenoh
(``python -m mulebot.services.sim``, ``mulebot sim``)."""
