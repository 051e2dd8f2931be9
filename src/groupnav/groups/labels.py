"""The labelled groups of ``groups/`` carried over to Social GAN windows of the same scenes.

The Social GAN files and the labelled sequences share pedestrian ids (design.md §6:
equal for ETH, HOTEL, ZARA1, ZARA2; mostly equal for students003). A window's pedestrian
takes the label of the labelled track with its id only where both tracks start and end
within ``MATCH_FRAMES`` video frames of each other; other pedestrians stay unlabelled.
"""

from __future__ import annotations

import numpy as np

from groupnav.groups.data import LabelledSequence

# Social GAN scene (file stem) → labelled sequence
SCENE_SEQUENCE = {
    "biwi_eth": "eth",
    "biwi_hotel": "hotel",
    "crowds_zara01": "zara01",
    "crowds_zara02": "zara02",
    "students003": "students03",
}
MATCH_FRAMES = 15  # video frames: 1.5 Social GAN steps, which absorbs the two sources' sampling phases


def window_group_ids(windows, sequences: dict[str, LabelledSequence]) -> tuple[np.ndarray, np.ndarray]:
    """``(group, labelled)``, both (W, N): the merged group id of each window slot (−1 for a
    loner, an unlabelled pedestrian or padding) and whether the slot matched a labelled track.
    Group ids are offset per sequence, so ids of different scenes never meet."""
    from groupnav.data.splits import scene_of
    from groupnav.data.trajectories import read_trajectory_file

    group = np.full(windows.mask.shape, -1)
    labelled = np.zeros(windows.mask.shape, bool)
    offset = 0
    for f, path in enumerate(windows.files):  # a handful of files, each vectorised
        name = SCENE_SEQUENCE.get(scene_of(path))
        if name is None or name not in sequences:
            continue
        seq = sequences[name]
        rows = read_trajectory_file(path).rows
        ids, inverse = np.unique(rows[:, 1].astype(int), return_inverse=True)
        first = np.full(len(ids), np.inf)
        last = np.full(len(ids), -np.inf)
        np.minimum.at(first, inverse, rows[:, 0])
        np.maximum.at(last, inverse, rows[:, 0])
        seq_first = np.where(seq.present, seq.frames[None, :], np.iinfo(int).max).min(1)
        seq_last = np.where(seq.present, seq.frames[None, :], -1).max(1)
        where = np.searchsorted(seq.ids, ids).clip(max=len(seq.ids) - 1)
        matched = (
            (seq.ids[where] == ids)
            & (np.abs(seq_first[where] - first) <= MATCH_FRAMES)
            & (np.abs(seq_last[where] - last) <= MATCH_FRAMES)
        )
        file_group = np.where(matched, np.where(seq.group[where] >= 0, seq.group[where] + offset, -1), -1)
        slots = (windows.file_index == f)[:, None] & windows.mask
        k = np.searchsorted(ids, windows.ped_ids[slots].astype(int))
        group[slots], labelled[slots] = file_group[k], matched[k]
        offset += int(seq.group.max(initial=-1)) + 1
    return group, labelled
