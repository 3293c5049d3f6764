"""Shared fixtures: the repository's datasets and its command-line binary."""

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
CRAIG = REPO / "datasets" / "craig-2017"


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def cli() -> str:
    """The CLI built from the same sources (SPRINGID_CLI, else target/release/springid, built if missing)."""
    given = os.environ.get("SPRINGID_CLI")
    if given:
        return str((REPO / given).resolve())
    path = REPO / "target" / "release" / "springid"
    if not path.exists():
        cargo = shutil.which("cargo")
        assert cargo, "the CLI comparison needs cargo to build target/release/springid"
        subprocess.run([cargo, "build", "--release", "--bin", "springid"], cwd=REPO, check=True)
    return str(path)


@pytest.fixture()
def dataset_copy(tmp_path: pathlib.Path) -> pathlib.Path:
    """A writable copy of the craig-2017 dataset (to break on purpose)."""
    dest = tmp_path / "craig-2017"
    shutil.copytree(CRAIG, dest)
    return dest
