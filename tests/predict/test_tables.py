"""Table I extras: the group-percentage row."""


def test_group_percentages_follow_the_labelled_sequences(data_root, groups_dir):
    from groupnav.groups.data import SPLIT_SEQUENCE
    from groupnav.predict.tables import group_percentages

    pct = group_percentages(data_root)
    assert set(pct) == {*SPLIT_SEQUENCE, "avg"}
    assert 0 < pct["hotel"] < pct["zara1"] < 100  # few groups in HOTEL, many in ZARA1 (paper: 19 % vs 70 %)
    assert abs(pct["avg"] - sum(pct[s] for s in SPLIT_SEQUENCE) / 5) < 1e-9
