"""The delivery mission's pure cores: the state machine (:mod:`.machine`), the seeded scenario
(:mod:`.scenario`) and its frames (:mod:`.frames`). The run that drives them is
:mod:`mulebot.apps.delivery` (``mulebot deliver``). See ``docs/arms.md``."""
