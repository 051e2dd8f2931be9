"""The `groupnav` command line: one entry point, one subcommand per subsystem.

The command line is the top layer: each module here (``groupnav.cli.nav`` for ``groupnav
nav``, ...) exposes ``register(subparsers)``, and the parser of each command sets ``func``
to a callable taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

from groupnav import __version__
from groupnav.errors import GroupnavError

# Modules whose ``register`` adds subcommands, in the order of ``groupnav --help``.
COMMAND_MODULES = ("data", "predict", "groups", "sim", "nav", "demo", "replay", "bench")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groupnav",
        description="Socially compliant crowd navigation by following social groups.",
    )
    parser.add_argument("--version", action="version", version=f"groupnav {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"groupnav.cli.{name}").register(subparsers)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that files are closed and worker pools shut down (the
    default action would end the process at once and leave joblib's workers running)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return _run(args)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args) or 0)
    except GroupnavError as exc:
        print(f"groupnav: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # Output piped into `head` and the like: not an error of ours.
        sys.stderr.close()
        return 0
    except OSError as exc:  # a path given that cannot be read or written (--out on a read-only disk, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"groupnav: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        print(f"groupnav: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return 143 if terminated else 130


if __name__ == "__main__":
    sys.exit(main())
