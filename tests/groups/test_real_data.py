"""Light checks on the real labelled sequences (skipped without GROUPNAV_DATA)."""

from pathlib import Path

import numpy as np
import pytest

from groupnav.groups.data import load_sequence
from groupnav.groups.evaluate import score
from groupnav.groups.pairs import sequence_pair_frames
from groupnav.groups.spencer import spencer_proba

# Pair-frame F1 of SPENCER's classifier (design.md §6): the baseline must reproduce it.
REFERENCE_F1 = {"hotel": 0.71, "zara01": 0.86}


@pytest.mark.parametrize("name", sorted(REFERENCE_F1))
def test_spencer_reproduces_reference_f1(groups_dir: Path, name: str):
    seq = load_sequence(groups_dir / name)
    pf = sequence_pair_frames(seq)
    result = score(seq, pf, spencer_proba(pf.spencer), np.ones(seq.positions.shape[1], bool), 0.5)
    assert result["pair_frame"]["f1"] == pytest.approx(REFERENCE_F1[name], abs=0.02)
    assert 0.0 < result["group_mitre"]["f1"] <= 1.0
