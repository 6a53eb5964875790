"""The house's layers (pyproject.toml [tool.importlinter]): an arrow pointing the wrong way fails the suite."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _lint_imports() -> list[str]:
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail("lint-imports is missing: it is a test dependency (pip install -e '.[test]')")
    return [exe, "--no-cache"]


def test_import_contracts_are_kept():
    r = subprocess.run(_lint_imports(), cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]


def test_a_wrong_arrow_breaks_the_contract(tmp_path):
    """The check can fail: a copy of the tree where protocols imports the planner is refused."""
    for pkg in ("protocols", "planner", "world", "agents", "deploy"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.json", "*.fjs",
                                                                                     "*.csv", "*.md", "*.toml"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "protocols" / "upward.py").write_text("from planner.engine import solve  # points up\n")
    r = subprocess.run(_lint_imports(), cwd=tmp_path, capture_output=True, text=True, timeout=240,
                       env={"PYTHONPATH": str(tmp_path), "PATH": str(Path(sys.executable).parent)})
    assert r.returncode != 0 and "protocols.upward" in r.stdout, r.stdout[-3000:]
