"""The gait scheduler: a pure planner (phase, swing, stability, feedback) and the Zenoh node around it.

Core (no Zenoh, no pybullet): :mod:`services.gait.gaits` (patterns), :mod:`services.gait.phase` (clock and
blends), :mod:`services.gait.swing`, :mod:`services.gait.crawl` and :mod:`services.gait.stability` (the
crawl's body sway and support margins), :mod:`services.gait.feedback`, :mod:`services.gait.planner` (the
step function). Node: :mod:`services.gait.node` (``python -m services.gait``, ``mulebot gait``). Drivers:
:mod:`services.gait.simloop` (the chain in one process on the pybullet world) and
:mod:`services.gait.walk` (``mulebot walk``: the whole stack over Zenoh).
"""
