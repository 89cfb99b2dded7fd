"""Walk analysis: a summary (distance, speed, drift, attitude, falls, margins, measured gait) and plots.

:mod:`.summary` takes ``(key, message, stamp_ns)`` from a live stream or a recording;
:mod:`.plot` draws the PNGs (``mulebot plot FILE.mcap``).
"""
