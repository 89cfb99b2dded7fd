"""The pybullet simulator: a pure world core (no Zenoh) and the Zenoh node that serves it."""
