"""The robot model: its one spec, the URDF generated from it, and analytic kinematics. Pure: no I/O."""
