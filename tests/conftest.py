"""Shared fixtures: the real CMU data, headless GL and a browser, and how their absence is handled.

The data folder is ``$AVATAR_ADAPT_DATA`` or else ``../shared/mocap/cmu`` beside the repository.
Tests that need it use the ``cmu_dir`` fixture, rendering tests ``headless_gl``, the report's
browser test ``chromium``: each skips with a reason when the resource is absent, and fails
instead when its ``AVATAR_ADAPT_REQUIRE_*=1`` is set (as CI sets all three).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from bench.errors import BenchError
from bench.probe.render import select_gl

REPO = Path(__file__).resolve().parents[1]


def cmu_data_dir() -> Path:
    env = os.environ.get("AVATAR_ADAPT_DATA")
    return Path(env) if env else REPO.parent / "shared" / "mocap" / "cmu"


def missing(msg: str, require: str) -> None:
    """A resource is absent: fail when ``$require`` is "1" (CI installs it), else skip with ``msg``."""
    if os.environ.get(require) == "1":
        pytest.fail(f"{msg}; {require}=1 makes this a failure")
    pytest.skip(msg)


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    d = cmu_data_dir()
    if not (d / "README.md").exists():
        missing(f"CMU clips not found at {d} (set AVATAR_ADAPT_DATA or put ../shared beside the repo)",
                "AVATAR_ADAPT_REQUIRE_DATA")
    return d


@pytest.fixture(scope="session")
def headless_gl() -> str:
    """The MuJoCo GL backend offscreen rendering uses (egl or osmesa)."""
    try:
        return select_gl()
    except BenchError as e:
        missing(str(e), "AVATAR_ADAPT_REQUIRE_GL")
        raise


@pytest.fixture(scope="session")
def chromium() -> str:
    """Path of Debian's chromium (or chromium-browser)."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None and Path("/usr/bin/chromium").exists():
        exe = "/usr/bin/chromium"
    if exe is None:
        missing("chromium not installed (apt-get install chromium)", "AVATAR_ADAPT_REQUIRE_BROWSER")
    return str(exe)
