"""The applications: one-shot runs composed of the services and cores below them (``mulebot walk``, the
in-process gait chain, ``mulebot deliver``). Nothing below this layer imports it."""
