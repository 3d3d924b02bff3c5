"""Paths the tests share: the repository's assets and the `cdsim` binary of the Rust build."""

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ASSETS = ROOT / "assets"
#: A short task (2 s: 0.3 s hold, 1.5 s stroke to 8 mm in an 8 mm hole), as the smoke sweep's.
SHORT = {"task.duration": 2.0, "task.hold": 0.3, "task.insertion_time": 1.5, "task.depth": 0.008,
         "hole.depth": 0.008}


def scenario(name: str) -> str:
    return str(ASSETS / "scenarios" / f"{name}.toml")


@pytest.fixture(scope="session")
def cdsim_bin() -> str:
    """The CLI of the same build (`cargo test --workspace --release` builds it)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for p in (os.environ.get("CDSIM_BIN"), target / "release" / "cdsim", shutil.which("cdsim")):
        if p and Path(p).is_file():
            return str(p)
    pytest.fail("the cdsim binary is not built: run `cargo build --release` (or set CDSIM_BIN)")
