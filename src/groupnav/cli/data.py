"""``groupnav data check``: validate every trajectory file and count windows per split."""

from __future__ import annotations

import argparse
import sys

from tqdm import tqdm

from groupnav.data import pinned
from groupnav.data.paths import data_subdir
from groupnav.data.splits import PART_DIRS, PARTS, SPLITS, load_split, part_files
from groupnav.data.trajectories import read_trajectory_file
from groupnav.data.windows import WindowConfig
from groupnav.report import markdown_table, print_json

CHECK_HORIZONS = (8, 12)  # the two Social GAN protocols: 8 → 8 and 8 → 12


def check_data(data_dir: str | None, obs_len: int = 8, progress: bool = True) -> dict:
    eth_ucy = data_subdir("eth_ucy", data_dir)
    files = []
    paths = [(part, path) for part in ("test", "train", "val") for path in part_files(eth_ucy, part)]
    for part, path in tqdm(paths, desc="reading files", disable=not progress, leave=False):
        data = read_trajectory_file(path)
        files.append(
            {
                "name": path.name,
                "part": PART_DIRS[part],
                "rows": len(data.rows),
                "frames": data.num_frames,
                "peds": data.num_peds,
            }
        )
    splits: dict = {}
    jobs = [(s, p, part) for s in SPLITS for p in CHECK_HORIZONS for part in PARTS]
    for split, pred_len, part in tqdm(jobs, desc="windowing splits", disable=not progress, leave=False):
        windows = load_split(split, part, WindowConfig(obs_len=obs_len, pred_len=pred_len), data_dir)
        entry = splits.setdefault(split, {}).setdefault(f"{obs_len}+{pred_len}", {})
        entry[part] = {"sequences": windows.num_windows, "peds": windows.num_peds}
    return {"data_dir": str(eth_ucy), "files": files, "splits": splits}


def _cmd_check(args: argparse.Namespace) -> int:
    result = check_data(args.data_dir, progress=not args.json)
    result["differences"] = None if args.custom else pinned.differences(result["files"], result["splits"])
    code = 1 if result["differences"] else 0
    for line in result["differences"] or ():
        print(f"groupnav: data check: {line}", file=sys.stderr)
    if code:
        print(
            f"groupnav: data check: {len(result['differences'])} difference(s) from the Social GAN files; "
            "for other data, pass --custom",
            file=sys.stderr,
        )
    if args.json:
        print_json(result)
        return code
    pinned_note = "" if args.custom or code else ", files and counts as the Social GAN protocol pins them"
    print(f"data: {result['data_dir']} — {len(result['files'])} files, all lines valid{pinned_note}\n")
    print(
        markdown_table(
            ["file", "folder", "rows", "frames", "pedestrians"],
            [[f["name"], f["part"], f["rows"], f["frames"], f["peds"]] for f in result["files"]],
        )
    )
    print("\nwindows per split (sequences / pedestrian-trajectories):\n")
    rows = []
    for split, horizons in result["splits"].items():
        for horizon, parts in horizons.items():
            rows.append([split, horizon] + [f"{parts[p]['sequences']} / {parts[p]['peds']}" for p in PARTS])
    print(markdown_table(["split", "obs+pred", *PARTS], rows))
    return code


def add_data_dir_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data-dir", help="data root holding eth_ucy/ and groups/ (default: $GROUPNAV_DATA, else ./data)"
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    data = subparsers.add_parser("data", help="data set tools")
    sub = data.add_subparsers(dest="data_command", metavar="SUBCOMMAND", required=True)
    check = sub.add_parser("check", help="validate all ETH/UCY files and count windows per split")
    add_data_dir_option(check)
    check.add_argument(
        "--custom",
        action="store_true",
        help="data of your own: do not compare the files and "
        "counts with the Social GAN protocol's (exit 1 where they differ)",
    )
    check.add_argument("--json", action="store_true", help="print the counts as JSON")
    check.set_defaults(func=_cmd_check)
