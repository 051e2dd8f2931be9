"""``groupnav bench [--only NAME,...] [--json]``: the benchmark suites of each subsystem.

A suite is a module ``groupnav.bench.<name>`` with ``run() -> dict`` returning
its figures (seconds, ratios, rates); ``benchmarks/`` holds thin scripts that
call the same functions.
"""

from __future__ import annotations

import argparse
import importlib
import os

from groupnav.errors import GroupnavError
from groupnav.report import print_json

SUITES = ("data", "predict", "groups", "sim", "nav")


def available_suites() -> list[str]:
    names = []
    for name in SUITES:
        try:
            importlib.import_module(f"groupnav.bench.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"groupnav.bench.{name}":
                continue
            raise
        names.append(name)
    return names


def run_suites(names: list[str]) -> dict:
    return {name: importlib.import_module(f"groupnav.bench.{name}").run() for name in names}


def _format(figures: dict, indent: str = "  ") -> list[str]:
    lines = []
    for key, value in figures.items():
        if isinstance(value, dict):
            lines.append(f"{indent}{key}:")
            lines += _format(value, indent + "  ")
        elif isinstance(value, float):
            lines.append(f"{indent}{key}: {value:.4g}")
        else:
            lines.append(f"{indent}{key}: {value}")
    return lines


def _cmd_bench(args: argparse.Namespace) -> int:
    available = available_suites()
    names = available if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in available]
    if unknown:
        raise GroupnavError(f"unknown benchmark suite(s) {', '.join(unknown)}; valid: {', '.join(available)}")
    if args.data_dir:
        # Suites find data the way every command does; --data-dir applies to all of them.
        os.environ["GROUPNAV_DATA"] = args.data_dir
    results = run_suites(names)
    if args.json:
        print_json(results)
    else:
        for name, figures in results.items():
            print(f"{name}:")
            print("\n".join(_format(figures)))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help="run speed and memory benchmarks")
    p.add_argument("--only", help="comma-separated suites (default: all available)")
    p.add_argument("--data-dir", help="data root for suites that read data sets (default: $GROUPNAV_DATA, else ./data)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=_cmd_bench)
