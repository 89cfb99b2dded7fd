"""The frame every mulebot service runs in: flags, Zenoh session, context, queries, lifecycle.

A service's node module provides ``configure(parser)``, ``service(args) -> Service`` and ``run(args) -> int``
(the ``mulebot`` CLI calls them) and a ``__main__.py`` so that ``python -m mulebot.services.<name>`` works::

    from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable

    def configure(parser: argparse.ArgumentParser) -> None:
        add_service_flags(parser)

    def setup(ctx: ServiceContext) -> None:          # declare everything here; it runs before readiness
        declare_json_queryable(ctx, IK_LEG, IkLegRequest, solve_leg)   # handler: request model -> reply model
        ctx.subscribe(CMD_FEET, FootTargets, on_feet)                    # callback: validated model
        ctx.publisher(CMD_JOINTS["legs"])                                # declared now, published from on_feet

    def service(args: argparse.Namespace) -> Service:
        return Service("ik", args, setup, follow_clock=False)          # its commands carry their targets' stamps

    def run(args: argparse.Namespace) -> int:
        return service(args).run()

Flags (:func:`add_service_flags`): ``--connect ENDPOINT`` and ``--listen ENDPOINT`` (repeatable), ``--mode
{client,peer,router}``, ``--config FILE`` (Zenoh JSON5; else ``$ZENOH_CONFIG``), ``--robot ID`` (default
``mule1``; ``add_service_flags(parser, robot_default=None)`` makes it an optional filter), ``--log-level``.
The file is read first and flags override it. Without a file: client mode,
``tcp/127.0.0.1:7447``, multicast scouting off (services reach each other through a router). ``mulebot up``
and the commands' own stacks start theirs with ``--mode peer --listen tcp/127.0.0.1:0``: the router's gossip
tells each peer of the others, and they link directly.

:func:`run_service` ``(name, args, setup, *, follow_clock=True) -> int`` (what :meth:`Service.run` calls): opens
the session (``with``), builds the :class:`ServiceContext`, keeps the sim clock's newest sample for
``ctx.now_ns()`` (unless ``follow_clock=False``), calls ``setup(ctx)``, then declares the liveliness token
``mulebot/<robot>/alive/<name>`` (readiness = token present) plus a queryable on the same key answering
:class:`mulebot.schemas.health.ServiceHealth`. It waits on ``ctx.stop`` (set by SIGINT/SIGTERM or
``ctx.shutdown(code)``), undeclares everything, closes the session and returns the exit code; an exception while
opening or in ``setup`` is logged and returns 1. :func:`started_service` (:meth:`Service.started`) is the same as
a context manager without signal handling (tests run a service in-process with it).

:class:`ServiceContext`:

- ``session``, ``service``, ``robot``, ``log`` (JSON lines on stderr: ``ts_ns, level, service, robot, msg``
  and keyword fields: ``ctx.log.info("msg", leg=...)``), ``stop`` (threading.Event), ``counters``.
- ``key(pattern, **params)``: ``mulebot.schemas.registry.key_for`` with this robot; ``resolve(key)`` fills a pattern
  and leaves a concrete key alone. Every ``key`` argument below takes either.
- ``publisher(key)``: cached, ``application/json``; congestion control BLOCK on ``/cmd/`` and ``/state/``
  keys (a lost command or state sample is a wrong robot; a fast burst with DROP loses samples), DROP elsewhere
  (``publisher(key, congestion_control)`` overrides the rule). A node declares its publishers in ``setup``, so
  that what it declares is known at readiness.
- ``publish(key, model)``: ``model.model_dump_json()`` on that publisher; ``publish_all([(key, model), ...])``:
  all serialised first, then put back to back (one wake-up for a subscriber of several), returning the
  monotonic time just before the first put.
- ``subscribe(key, model, callback)``: validates each sample into ``model``; invalid samples and callback
  exceptions are logged (rate-limited) and counted in ``counters`` (``invalid:<key>``,
  ``callback_error:<key>``), never raised. Callbacks run on Zenoh's threads, each subscription's on a thread
  of its own, so two subscriptions' callbacks need not run in the order their samples came;
  ``subscribe_in_order(key, model, callback)`` runs its callback on Zenoh's receiving thread, in the order the
  link brought the samples.
- ``latest(key, model)``: the newest sample only, kept by Zenoh (a ring of one: no Python thread wakes for an
  arrival) and decoded when read; ``queued(key, model)``: the samples in
  arrival order (the newest :data:`~mulebot.bus.context.QUEUED_CAPACITY`), queued by Zenoh and decoded when
  drained (``drain()``), for inputs another stream's callback takes in order (the gait takes its commands and
  contacts at each base state sample).
- ``declare_ring(key_expr[, capacity])`` (raw samples into a ring of the newest: never stops the link),
  ``declare_subscriber(key_expr[, callback])`` (raw samples; without a callback a FIFO channel),
  ``declare_queryable(key, callback)``, ``declare_token(key)``: the other declarations, each kept until close.
- ``declarations``: every declaration so far, as :class:`Declaration` (role and key expression);
  :func:`check_declarations` compares a service's with the topology, both ways, and raises
  :class:`TopologyMismatchError` naming the service and each key (:mod:`mulebot.bus.declarations`).
- ``now_ns()``: the latest ``mulebot/<robot>/clock`` stamp while the sim publishes it, else
  ``time.time_ns()`` (as ROS's use_sim_time; stale after 2 s, see :mod:`mulebot.bus.clock`).
- ``keep(entity)``: undeclare ``entity`` at close; ``shutdown(code)``: stop the service with ``code``.
- ``close()``: undeclares every entity, newest first, then, once the subscriber callbacks still running have
  returned, the publishers they may be publishing on.

Queries (:mod:`mulebot.bus.query`): ``declare_json_queryable(ctx, key, RequestModel, handler)``
answers every bad request with ``reply_err`` and an ErrorReply (``invalid_json``, ``invalid_request``, the
MulebotError's code and details, or ``internal``). ``query_json(session, key, payload, timeout_s=10,
*, reply_model=None)`` returns the reply model (default from the registry) or raises ServiceError whose
``details["reply"]`` is the error reply as a dict (``details["reply"]["error"] == "unreachable"``).

Also: ``open_session(args)``, ``zenoh_config(args)``, ``router_config(listen, config_file=None)``,
``client_config(connect, wait_s=0)``, ``wait_token(session, key, timeout_s)``, ``wait_for_stop(event)`` (a
process's main thread waiting to be stopped by a signal: it wakes to run the handler),
``free_loopback_endpoint()`` (a ``tcp/127.0.0.1:<free port>`` endpoint, for tests, benches and ``mulebot walk``).

CPU priority (:mod:`mulebot.bus.priority`): :meth:`Service.run` takes the catalog entry's niceness and, for the
control loop's processes, the real-time scheduling policy where granted (``take_priority``), before the session
opens; :func:`run_service` logs what was taken, a refusal as a warning. ``pace_this_thread(real_time)`` lets a
thread that turns to batch work give the policy up (the sim's loop, run free or in lock-step).
"""

from mulebot.bus.config import (
    DEFAULT_ROUTER,
    add_service_flags,
    client_config,
    free_loopback_endpoint,
    open_session,
    router_config,
    zenoh_config,
)
from mulebot.bus.context import JSON, ServiceContext
from mulebot.bus.declarations import Declaration, TopologyMismatchError, check_declarations
from mulebot.bus.log import ServiceLogger
from mulebot.bus.query import declare_json_queryable, query_json
from mulebot.bus.service import Service, SignalStop, bound_cleanup, run_service, started_service, wait_for_stop
from mulebot.bus.tokens import wait_token

__all__ = [
    "DEFAULT_ROUTER",
    "JSON",
    "Declaration",
    "Service",
    "ServiceContext",
    "ServiceLogger",
    "SignalStop",
    "TopologyMismatchError",
    "add_service_flags",
    "bound_cleanup",
    "check_declarations",
    "client_config",
    "declare_json_queryable",
    "free_loopback_endpoint",
    "open_session",
    "query_json",
    "router_config",
    "run_service",
    "started_service",
    "wait_for_stop",
    "wait_token",
    "zenoh_config",
]
