"""The one catalog of mulebot's service processes: each one's name on the bus, the module that runs it, its
``mulebot`` subcommand and summary, and whether ``mulebot up`` starts it.

The ``mulebot`` command line, the supervisor's table and the deployment are derived from it or tested
against it; :data:`mulebot.schemas.health.ServiceName` names these services plus the parties that are not
processes of this catalog (``client``: any tool outside the deployed services).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from mulebot.schemas.health import ServiceName


@dataclass(frozen=True)
class ServiceInfo:
    """One service process: ``python -m <module>`` runs it, ``mulebot <command>`` too."""

    name: ServiceName
    module: str
    command: str
    summary: str
    in_up: bool
    """Started by ``mulebot up`` (and by compose's default profile)."""
    niceness: int = 0
    """How much of its CPU priority the process gives up at start (``os.nice``): the control loop (sim, gait, IK)
    keeps the default, so that on a small computer the state's answer is not queued behind the observers
    (recorder, viz, FK, the mission's planning) that the same state wakes; the arm controller, which streams
    commands only while it moves, gives up a little. Raising niceness needs no privilege. It orders the
    processes of one scheduling group: ``mulebot up``'s children share one; each compose container is a
    group of its own, so compose gives each container :attr:`cpu_shares` instead."""

    realtime_priority: int = 0
    """The real-time (``SCHED_FIFO``) priority the process asks for at start, 0 for none
    (:mod:`mulebot.bus.priority`). The control loop's three ask for one: a real-time task preempts the observers
    that the same state wakes at once, where niceness only weighs their shares. Granted only with
    ``CAP_SYS_NICE`` (root, or a container with the capability and a real-time budget); refused, the process
    keeps its niceness and logs so."""

    @property
    def cpu_shares(self) -> int:
        """The container's CPU weight (compose ``cpu_shares``): the kernel's weight of :attr:`niceness`."""
        return CFS_WEIGHT_BY_NICENESS[self.niceness]


CFS_WEIGHT_BY_NICENESS: Final = (
    1024, 820, 655, 526, 423, 335, 272, 215, 172, 137, 110, 87, 70, 56, 45, 36, 29, 23, 18, 15,
)  # fmt: skip
"""The Linux scheduler's weight of a task at niceness 0 to 19 (``sched_prio_to_weight`` in kernel/sched/core.c;
each step is about 1.25 times less CPU under contention). A cgroup's ``cpu.shares`` is the same weight, so a
container given the weight of a niceness competes with the others as a process at that niceness would."""


CONTROL_PRIORITY: Final = 10
"""The real-time priority of the control loop's processes (sim, gait, IK): one level for all three, so none
preempts another (the chain runs one after the other), all above every normal task and below the kernel's
own real-time threads."""
OBSERVER_NICENESS: Final = 10
"""The niceness of the services that watch, record or plan rather than close the control loop."""
ARM_NICENESS: Final = 5

SERVICE_CATALOG: Final[tuple[ServiceInfo, ...]] = (
    ServiceInfo("sim", "mulebot.services.sim", "sim", "run the pybullet simulator service", True,
                realtime_priority=CONTROL_PRIORITY),
    ServiceInfo(
        "ik", "mulebot.services.ik", "ik", "run the IK service (mulebot/ik/leg, mulebot/ik/arm, and the foot-target "
        "stream)", True, realtime_priority=CONTROL_PRIORITY,
    ),
    ServiceInfo("fk", "mulebot.services.fk", "fk", "run the FK service (mulebot/fk, and joint states to frame states)",
                True, niceness=OBSERVER_NICENESS),
    ServiceInfo("gait", "mulebot.services.gait", "gait", "run the gait scheduler service", True,
                realtime_priority=CONTROL_PRIORITY),
    ServiceInfo(
        "arms", "mulebot.services.arms", "arms", "run the arm-control service: Cartesian tool goals → planned joint "
        "commands", True, niceness=ARM_NICENESS,
    ),
    ServiceInfo(
        "viz", "mulebot.services.viz", "viz", "run the viz service: foxglove.FrameTransforms and foxglove.SceneUpdate "
        "from state", True, niceness=OBSERVER_NICENESS,
    ),
    ServiceInfo(
        "mission", "mulebot.services.mission", "mission", "run the mission service: deliveries on request, through "
        "the arms and gait services", True, niceness=OBSERVER_NICENESS,
    ),
    ServiceInfo("recorder", "mulebot.services.recorder", "record", "record mulebot/** (or a filter) into an MCAP file",
                False, niceness=OBSERVER_NICENESS),
    ServiceInfo("replay", "mulebot.services.replay", "replay",
                "publish a recording back onto Zenoh with its original timing", False),
)  # fmt: skip
"""Every service process, in start order (the sim first: the others follow its clock)."""

SUPERVISOR_PID_ENV: Final = "MULEBOT_SUPERVISOR_PID"
"""Set by ``mulebot up`` in each child's environment to its own pid: a service that finds it has the kernel
stop it when that process dies (:func:`mulebot.bus.service.run_service`), so a supervisor killed before it could
stop its children leaves none running."""

SERVICE_BY_NAME: Final[dict[str, ServiceInfo]] = {info.name: info for info in SERVICE_CATALOG}
