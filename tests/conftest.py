"""Shared fixtures: the real data sets are found through GROUPNAV_DATA, else tests skip."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from groupnav.core import jit

SKIP_MESSAGE = (
    "real data sets not found: set GROUPNAV_DATA to a folder with eth_ucy/ and groups/ "
    "(see README 'Data'; CI sets it to ../shared/data)"
)


def _data_root() -> Path | None:
    value = os.environ.get("GROUPNAV_DATA")
    if value and Path(value).is_dir():
        return Path(value)
    return None


@pytest.fixture(scope="session")
def data_root() -> Path:
    root = _data_root()
    if root is None:
        pytest.skip(SKIP_MESSAGE)
    return root


@pytest.fixture(scope="session")
def eth_ucy_dir(data_root: Path) -> Path:
    path = data_root / "eth_ucy"
    if not path.is_dir():
        pytest.skip(SKIP_MESSAGE)
    return path


@pytest.fixture(scope="session")
def groups_dir(data_root: Path) -> Path:
    path = data_root / "groups"
    if not path.is_dir():
        pytest.skip(SKIP_MESSAGE)
    return path


@pytest.fixture(params=["compiled", "numpy"])
def kernel_path(request, monkeypatch):
    """Runs a test with the numba kernels of the fast paths and with the numpy operations
    they replace (``groupnav.core.jit``)."""
    if request.param == "compiled" and not jit.AVAILABLE:
        pytest.skip("numba not installed (pip install groupnav[fast])")
    if request.param == "numpy":
        monkeypatch.setattr(jit, "AVAILABLE", False)
    return request.param
