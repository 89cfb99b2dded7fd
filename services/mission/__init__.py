"""The delivery mission: a pure state machine (:mod:`services.mission.machine`), the seeded scenario, and the
in-process sim runner behind ``mulebot deliver`` (:mod:`services.mission.deliver`). See ``docs/arms.md``."""
