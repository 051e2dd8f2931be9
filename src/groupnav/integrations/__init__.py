"""Bridges to other tools: Foxglove (MCAP recordings), Gymnasium, ROS bag replay.

Each bridge needs an optional extra (``pip install 'groupnav[foxglove]'``, ``[gym]``,
``[rosbags]``); its packages are imported only when the bridge is used, so the rest of
groupnav works without them, and a missing one is a :class:`GroupnavError` naming the
extra to install (docs/integrations.md).
"""

from __future__ import annotations

import importlib
from types import ModuleType

import numpy as np
from scipy.sparse.csgraph import connected_components

from groupnav.errors import GroupnavError
from groupnav.planning.social import Waypoint


def require(module: str, extra: str) -> ModuleType:
    """``module`` imported, or a GroupnavError that says which extra provides it."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise GroupnavError(f"this needs the optional package {exc.name!r}, which is not installed: "
                            f"pip install 'groupnav[{extra}]'") from None


def plan_groups(plan: Waypoint | None) -> dict[int, int]:
    """Group label (0, 1, …) of each track the social planner put in a group with someone else,
    by track id, from the plan's I_ij; tracks alone, or not in the plan, are left out."""
    if plan is None or plan.same_group is None or plan.track_ids is None:
        return {}
    flags = np.asarray(plan.same_group, bool)[1:, 1:]  # row 0 is the robot
    _, labels = connected_components(flags, directed=False)
    size = np.bincount(labels)
    grouped = size[labels] >= 2
    _, dense = np.unique(labels[grouped], return_inverse=True)
    return {int(i): int(g) for i, g in zip(np.asarray(plan.track_ids)[grouped], dense)}
