"""Replay: ``mulebot replay FILE`` publishes a recording back with its timing.

Core :mod:`.schedule` (pure), node :mod:`.node`.
"""
