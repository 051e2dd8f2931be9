"""``groupnav demo``: the main job on built-in defaults.

Until the navigation stack lands, the demo is the prediction baseline table
(Linear, CV, CV-S on the five ETH/UCY splits) beside the published figures.
"""

from __future__ import annotations

import argparse

from groupnav.data.cli import add_data_dir_option
from groupnav.data.windows import WindowConfig
from groupnav.eval.tables import build_table, table_markdown
from groupnav.report import print_json

DEMO_MODELS = ["linear", "cv", "cv-s"]


def _cmd_demo(args: argparse.Namespace) -> int:
    table = build_table(DEMO_MODELS, WindowConfig(), 20, args.seed, data_dir=args.data_dir, progress=not args.json)
    if args.json:
        print_json(table)
    else:
        print("groupnav demo: prediction baselines on ETH/UCY (8 → 8 steps)\n")
        print(table_markdown(table))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("demo", help="the main job on built-in defaults")
    add_data_dir_option(p)
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=_cmd_demo)
