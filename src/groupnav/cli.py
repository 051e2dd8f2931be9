"""The `groupnav` command line: one entry point, one subcommand per subsystem.

Each subsystem owns its subcommands in its own ``cli`` module, which exposes
``register(subparsers)``; the parser for each command sets ``func`` to a
callable taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from typing import Callable, TypeVar

from groupnav import __version__
from groupnav.errors import GroupnavError, range_problem

T = TypeVar("T")

# Modules whose ``register`` adds subcommands; a module that is not there yet is skipped.
COMMAND_MODULES = (
    "groupnav.data.cli",
    "groupnav.predict.cli",
    "groupnav.groups.cli",
    "groupnav.sim.cli",
    "groupnav.nav.cli",
    "groupnav.demo",
    "groupnav.integrations.cli",
    "groupnav.bench.cli",
)


def checked_type(parse: Callable[[str], T], valid: Callable[[T], bool], expected: str) -> Callable[[str], T]:
    """An argparse ``type``: ``parse`` the text and keep it only if ``valid``, else a usage error
    "expected <expected>, got '<text>'"."""
    def convert(text: str) -> T:
        try:
            value = parse(text)
        except ValueError:
            value = None
        if value is None or not valid(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return convert


# The type of every --seed: numpy's generators take integers >= 0 only.
seed_arg = checked_type(int, lambda v: v >= 0, "an integer >= 0")


def number_arg(low: float | None = None, high: float | None = None, low_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` for a float flag: a finite number in [low, high] (``low_open``:
    (low, high]), by the test configs use (``errors.range_problem``); NaN and infinities never pass."""
    bounds = ([] if low is None else [f"{'>' if low_open else '>='} {low:g}"]) + ([] if high is None else [f"<= {high:g}"])
    return checked_type(float, lambda v: not range_problem(v, low, high, low_open),
                        " ".join(["a finite number", " and ".join(bounds)]).strip())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groupnav",
        description="Socially compliant crowd navigation by following social groups.",
    )
    parser.add_argument("--version", action="version", version=f"groupnav {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(subparsers)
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
