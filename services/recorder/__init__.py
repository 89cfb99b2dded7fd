"""The MCAP recorder: ``mulebot record`` (node), ``mulebot info``, ``mulebot recover``, and the tolerant reader.

Core: :mod:`.writer` (MCAP parts, flushes, splits), :mod:`.session` (start/stop/split/status), :mod:`.stats`,
:mod:`.channels` (schemas per key), :mod:`.provenance` (metadata, URDF). Node: :mod:`.node`. Reading:
:mod:`.reader` (``iter_messages(path)``, finished or truncated files).
"""
