"""The supervisor: ``mulebot up`` (a Zenoh router in-process plus every service as a supervised child)
and ``mulebot health`` (the live services, from their liveliness tokens).

Pure parts: :mod:`.catalog` (which services exist and how to start them) and
:mod:`.policy` (restart backoff, child states, the status table).
"""
