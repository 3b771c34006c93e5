"""Shared fixtures: where the real CMU data is, and how its absence is handled.

The data folder is ``$AVATAR_ADAPT_DATA`` or else ``../shared/mocap/cmu`` beside the repository.
Tests that need it use the ``cmu_dir`` fixture: they skip with a reason when it is absent, and
fail instead when ``AVATAR_ADAPT_REQUIRE_DATA=1`` (as CI sets).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def cmu_data_dir() -> Path:
    env = os.environ.get("AVATAR_ADAPT_DATA")
    return Path(env) if env else REPO.parent / "shared" / "mocap" / "cmu"


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    d = cmu_data_dir()
    if not (d / "README.md").exists():
        msg = f"CMU clips not found at {d} (set AVATAR_ADAPT_DATA or put ../shared beside the repo)"
        if os.environ.get("AVATAR_ADAPT_REQUIRE_DATA") == "1":
            pytest.fail(msg + "; AVATAR_ADAPT_REQUIRE_DATA=1 makes this a failure")
        pytest.skip(msg)
    return d
