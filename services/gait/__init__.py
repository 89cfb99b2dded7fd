"""The gait scheduler: a pure planner (phase, swing, stability, feedback) and the Zenoh node around it.

Core (no Zenoh, no pybullet): :mod:`.gaits` (patterns), :mod:`.phase` (clock and
blends), :mod:`.swing`, :mod:`.crawl` and :mod:`.stability` (the
crawl's body sway and support margins), :mod:`.feedback`, :mod:`.planner` (the
step function). Node: :mod:`.node` (``python -m mulebot.services.gait``, ``mulebot gait``). Drivers:
:mod:`mulebot.apps.simloop` (this node and the IK node on an in-memory bus beside the pybullet world) and
:mod:`mulebot.apps.stack_walk` (``mulebot walk``: the whole stack over Zenoh).
"""
