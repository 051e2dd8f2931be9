"""The `groupnav` command line: one entry point, one subcommand per subsystem.

The command line is the top layer: each module here (``groupnav.cli.nav`` for ``groupnav
nav``, ...) exposes ``register(subparsers)``, and the parser of each command sets ``func``
to a callable taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys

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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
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
    except KeyboardInterrupt:
        print("groupnav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
