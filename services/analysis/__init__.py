"""Walk analysis: a summary (distance, speed, drift, attitude, falls, margins, measured gait) and plots.

:mod:`.summary` takes ``(key, message, stamp_ns)`` from a live stream or a recording;
:mod:`.plot` draws the PNGs (``mulebot plot FILE.mcap``); :mod:`.window` is the recent speed that the live
status lines of ``mulebot walk`` and ``mulebot drive`` show.
"""
