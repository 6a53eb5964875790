"""The labs the world tests run in: the repository's scenario files, given explicitly (world/ finds no data)."""

from __future__ import annotations

from pathlib import Path

import pytest

SCENARIOS = Path(__file__).resolve().parents[2] / "deploy" / "scenarios"


@pytest.fixture(scope="session")
def kitting_lab_path() -> Path:
    return SCENARIOS / "kitting-lab.toml"


@pytest.fixture(scope="session")
def fetchbuild_lab_path() -> Path:
    return SCENARIOS / "fetchbuild-lab.toml"


@pytest.fixture(scope="session")
def kitting_lab(kitting_lab_path):
    from world.kitting.lab import load_lab

    return load_lab(kitting_lab_path)


@pytest.fixture(scope="session")
def fetchbuild_lab(fetchbuild_lab_path):
    from world.fetchbuild.lab import load_fetchbuild_lab

    return load_fetchbuild_lab(fetchbuild_lab_path)
