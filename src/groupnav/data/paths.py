"""Where the data sets live: ``--data-dir``, else ``$GROUPNAV_DATA``, else ``./data``.

The data root holds ``eth_ucy/`` (Social GAN format: ``all_data/``, ``train/``,
``val/``) and ``groups/`` (ETH/UCY sequences with social-group labels).
"""

from __future__ import annotations

import os
from pathlib import Path

from groupnav.errors import GroupnavError

ENV_VAR = "GROUPNAV_DATA"

HOW_TO_GET = (
    "The data sets are public: the ETH/UCY files in Social GAN format (as shipped with "
    "Social GAN or Trajectron++, experiments/pedestrians/raw/raw/) go in DATA/eth_ucy/"
    "{all_data,train,val}; the group-labelled sequences (OpenTraj datasets/ETH and "
    "datasets/UCY) go in DATA/groups/<sequence>/. Point groupnav at DATA with "
    f"--data-dir DATA or the {ENV_VAR} environment variable (default: ./data)."
)


def find_data_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The data root, checked to exist; raises a ``GroupnavError`` that says how to get it."""
    if explicit is not None:
        source, path = "--data-dir", Path(explicit)
    elif os.environ.get(ENV_VAR):
        source, path = ENV_VAR, Path(os.environ[ENV_VAR])
    else:
        source, path = "default", Path("data")
    if not path.is_dir():
        raise GroupnavError(f"data folder {str(path)!r} (from {source}) does not exist. {HOW_TO_GET}")
    return path


def data_subdir(name: str, explicit: str | os.PathLike | None = None) -> Path:
    """A named data set folder (``eth_ucy`` or ``groups``) under the data root.

    The root may also be that folder itself, so ``--data-dir path/to/eth_ucy`` works.
    """
    root = find_data_dir(explicit)
    if root.name == name:
        return root
    sub = root / name
    if not sub.is_dir():
        raise GroupnavError(f"data folder {str(root)!r} has no {name}/ subfolder. {HOW_TO_GET}")
    return sub
