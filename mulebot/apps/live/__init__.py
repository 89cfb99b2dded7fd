"""Live tools on a running robot: keyboard teleop in the terminal (``mulebot teleop``) and the Foxglove
WebSocket bridge (``mulebot live``).

Both are clients of the bus like any other operator tool: they publish ``cmd/velocity`` and ``cmd/gait``, ask
``sim/control`` and read ``state/*``. They never import the sim or a service's node; the pure cores they
reuse (the viz transforms and scene) are imported, not copied. Each splits a pure core (keys or client
messages in, commands out, time passed in) from the adapter that holds the terminal, the server and the bus.
"""
