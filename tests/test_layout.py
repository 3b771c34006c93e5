"""Project-level promises: the method never imports MuJoCo; CI runs the README's test command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_adapter_package_does_not_import_mujoco():
    code = ("import sys, adapter, adapter.adapter, adapter.mapping.space, adapter.motion.bvh, "
            "adapter.motion.asf; print('mujoco' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_metrics_package_does_not_import_mujoco():
    code = ("import sys, importlib, pkgutil, metrics\n"
            "for m in pkgutil.iter_modules(metrics.__path__):\n"
            "    importlib.import_module('metrics.' + m.name)\n"
            "print('mujoco' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def _readme_commands() -> list[str]:
    text = (REPO / "README.md").read_text()
    blocks = text.split("```bash")[1:3]
    return [b.split("```")[0].strip() for b in blocks]


def test_readme_opens_with_demo_and_test_commands():
    demo, tests = _readme_commands()
    assert demo.endswith("avatar-bench demo")
    assert "pytest" in tests


def test_ci_runs_exactly_the_readme_test_command():
    _, tests = _readme_commands()
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    assert tests in ci
    assert any("AVATAR_ADAPT_REQUIRE_DATA=1" in line for line in ci)


def test_ruff_is_clean():
    """The lint configured in pyproject.toml passes on the whole tree."""
    import shutil

    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    r = subprocess.run([ruff, "check", "."], capture_output=True, text=True, timeout=120,
                       cwd=REPO)
    assert r.returncode == 0, r.stdout[-3000:]
