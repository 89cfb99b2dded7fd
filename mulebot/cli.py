"""The ``mulebot`` command line: one subcommand per job, each in its own module, imported only when run.

Each subcommand module exposes ``configure(parser: argparse.ArgumentParser) -> None`` and
``run(args: argparse.Namespace) -> int``. ``mulebot --help`` lists them without importing any of them.

Output read through a pipe that closes early (``mulebot info FILE | head``) ends the command quietly with exit
status 141, as a program killed by SIGPIPE would: Python turns SIGPIPE into a ``BrokenPipeError``, which would
otherwise end in a traceback, and again at exit when the interpreter flushes stdout.

``mulebot --log-format text|json COMMAND`` forces the services' log format for the command and every process
it starts (it sets ``MULEBOT_LOG_FORMAT``, :mod:`mulebot.bus.log`); by default a terminal gets text and a pipe
or a file JSON lines.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from mulebot import __version__
from mulebot.bus.log import LOG_FORMAT_ENV, LOG_FORMATS
from mulebot.errors import MulebotError
from mulebot.schemas.catalog import SERVICE_CATALOG

SERVICE_COMMANDS: dict[str, tuple[str, str]] = {
    info.command: (f"{info.module}.node", info.summary) for info in SERVICE_CATALOG
}
"""One subcommand per service process, from the service catalog."""

SIGPIPE_EXIT = 128 + 13
"""The exit status of a command whose stdout reader went away (the shell's status for a SIGPIPE death)."""

COMMANDS: dict[str, tuple[str, str]] = {
    "urdf": ("mulebot.commands.urdf", "print the robot's URDF (generated from robot/spec.py) on stdout"),
    "validate": ("mulebot.commands.validate", "compare our FK/IK against pybullet on the same URDF; print tables"),
    "schemas": ("mulebot.commands.schemas", "export every message's JSON Schema into a directory"),
    "up": ("mulebot.services.supervisor.up", "start a Zenoh router and every service, supervised; Ctrl-C stops all"),
    "health": ("mulebot.services.supervisor.health", "list the live services (from their liveliness tokens)"),
    **SERVICE_COMMANDS,
    "drive": (
        "mulebot.apps.drive",
        "drive the robot of a running stack (mulebot up): a gait at a speed for a while, then stop",
    ),
    "walk": ("mulebot.apps.stack_walk", "walk the robot in the sim through the whole stack and print a summary"),
    "deliver": ("mulebot.apps.delivery.command", "run the delivery mission in the sim: pick up, carry, set down"),
    "teleop": (
        "mulebot.apps.live.teleop_command",
        "drive the robot from the keyboard (a bus client; dead man's switch)",
    ),
    "live": (
        "mulebot.apps.live.bridge",
        "serve the live robot to Foxglove or Lichtblick over WebSocket (ws://127.0.0.1:8765)",
    ),
    "console": (
        "mulebot.apps.live.console",
        "a browser console on viser: the live robot, gait, speed, stop, body height, parcels (http://127.0.0.1:8080)",
    ),
    "info": ("mulebot.services.recorder.info", "describe an MCAP recording: channels, schemas, counts, rates, gaps"),
    "recover": ("mulebot.services.recorder.recover", "rewrite a truncated MCAP recording into a valid, indexed one"),
    "plot": (
        "mulebot.services.analysis.plot",
        "draw gait diagram, foot trajectories, speed and attitude from a recording",
    ),
    "demo": ("mulebot.commands.demo", "the main job on the embedded default: validate, walk, record"),
}


def _build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mulebot",
        description="mulebot: a four-legged delivery robot with two arms, as Zenoh microservices.",
    )
    parser.add_argument("--version", action="version", version=f"mulebot {__version__}")
    parser.add_argument(
        "--log-format", choices=LOG_FORMATS, default=None,
        help=f"service log lines: text, JSON, or auto: text in a terminal, JSON otherwise (default: "
        f"${LOG_FORMAT_ENV}, else auto); also for every process the command starts",
    )  # fmt: skip
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    chosen = _chosen_command(argv)
    for name, (module_name, summary) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=summary, description=summary)
        if name == chosen:
            module = importlib.import_module(module_name)
            module.configure(command_parser)
            command_parser.set_defaults(_run=module.run)
    return parser


def _chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand's name: the first word that is neither an option nor the value of ``--log-format``."""
    words = iter(argv)
    for word in words:
        if word == "--log-format":
            next(words, None)
        elif not word.startswith("-"):
            return word
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mulebot`` console script."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = _build_parser(args_list)
    args = parser.parse_args(args_list)
    if args.log_format is not None:
        os.environ[LOG_FORMAT_ENV] = args.log_format  # read by each logger, inherited by each child process
    try:
        return int(args._run(args))
    except MulebotError as exc:
        print(f"mulebot {args.command}: error [{exc.code}]: {exc.message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return SIGPIPE_EXIT


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's flush at exit finds no closed pipe to fail on."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    finally:
        os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
