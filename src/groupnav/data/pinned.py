"""What ``groupnav data check`` expects of the Social GAN ETH/UCY files (design.md §2).

The test and train sequence counts and the test pedestrian counts are the protocol's
published regression figures; the val counts, the train and val pedestrian counts and
the rows of each file are those of the same 24 files as Social GAN ships them
(byte-identical in Trajectron++ and the Group-Navi GAN code), so that a truncated or
missing file is named rather than only lowering a split's count.
"""

from __future__ import annotations

# split → "obs+pred" → part → (sequences, pedestrian-trajectories)
WINDOWS: dict[str, dict[str, dict[str, tuple[int, int]]]] = {
    "eth": {
        "8+8": {"train": (3149, 34764), "val": (765, 6520), "test": (195, 614)},
        "8+12": {"train": (2785, 29809), "val": (660, 5349), "test": (70, 181)},
    },
    "hotel": {
        "8+8": {"train": (2930, 33866), "val": (733, 6304), "test": (443, 1714)},
        "8+12": {"train": (2594, 29152), "val": (621, 5136), "test": (301, 1053)},
    },
    "univ": {
        "8+8": {"train": (2509, 11812), "val": (667, 3547), "test": (955, 27349)},
        "8+12": {"train": (2076, 9231), "val": (530, 2708), "test": (947, 24334)},
    },
    "zara1": {
        "8+8": {"train": (2692, 32686), "val": (721, 6361), "test": (702, 2875)},
        "8+12": {"train": (2322, 28010), "val": (605, 5118), "test": (602, 2253)},
    },
    "zara2": {
        "8+8": {"train": (2518, 30048), "val": (642, 5365), "test": (956, 6622)},
        "8+12": {"train": (2112, 25507), "val": (501, 4173), "test": (921, 5833)},
    },
}

# "folder/file" → rows
ROWS: dict[str, int] = {
    "all_data/biwi_eth.txt": 5492,
    "all_data/biwi_hotel.txt": 6543,
    "all_data/crowds_zara01.txt": 5153,
    "all_data/crowds_zara02.txt": 9722,
    "all_data/crowds_zara03.txt": 5005,
    "all_data/students001.txt": 21813,
    "all_data/students003.txt": 17953,
    "all_data/uni_examples.txt": 2747,
    "train/biwi_eth_train.txt": 3666,
    "train/biwi_hotel_train.txt": 4946,
    "train/crowds_zara01_train.txt": 4307,
    "train/crowds_zara02_train.txt": 7621,
    "train/crowds_zara03_train.txt": 3708,
    "train/students001_train.txt": 18353,
    "train/students003_train.txt": 15641,
    "train/uni_examples_train.txt": 2266,
    "val/biwi_eth_val.txt": 1826,
    "val/biwi_hotel_val.txt": 1597,
    "val/crowds_zara01_val.txt": 846,
    "val/crowds_zara02_val.txt": 2101,
    "val/crowds_zara03_val.txt": 1297,
    "val/students001_val.txt": 3460,
    "val/students003_val.txt": 2312,
    "val/uni_examples_val.txt": 481,
}


def differences(files: list[dict], splits: dict) -> list[str]:
    """Each way ``check_data``'s ``files`` and ``splits`` differ from the pinned figures, one line each."""
    found = {f"{f['part']}/{f['name']}": f["rows"] for f in files}
    problems = [f"{name}: missing (expected {rows} rows)" for name, rows in ROWS.items() if name not in found]
    problems += [f"{name}: not a file of the protocol" for name in found if name not in ROWS]
    problems += [
        f"{name}: {found[name]} rows, expected {rows}"
        for name, rows in ROWS.items()
        if name in found and found[name] != rows
    ]
    for split, horizons in WINDOWS.items():
        for horizon, parts in horizons.items():
            for part, want in parts.items():
                got = splits.get(split, {}).get(horizon, {}).get(part)
                got = got and (got["sequences"], got["peds"])
                if got != want:
                    problems.append(
                        f"split {split} {part} {horizon}: {got[0]} sequences / {got[1]} pedestrians, "
                        f"expected {want[0]} / {want[1]}"
                        if got
                        else f"split {split} {part} {horizon}: not counted"
                    )
    return problems
