"""Shared fixtures: the ``haltere`` command the package is compared with, and a coarse
flight condition that keeps sweeps quick (the comparisons hold at any discretisation)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# A coarse stroke average: sweeps of many samples stay quick in a debug build.
COARSE = {"blade_elements": 6, "time_steps": 64}


def _cli_path() -> str:
    given = os.environ.get("HALTERE_CLI")
    if given:
        return given
    for profile in ("debug", "release"):
        p = REPO / "target" / profile / "haltere"
        if p.exists():
            return str(p)
    found = shutil.which("haltere")
    if found:
        return found
    pytest.fail(
        "the haltere command is needed to compare with: build it (cargo build -p haltere-cli) "
        "or set HALTERE_CLI to its path"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs the haltere command; returns its standard output, failing on an error."""
    exe = _cli_path()

    def run(*args: str) -> str:
        out = subprocess.run([exe, *args], capture_output=True, text=True)
        assert out.returncode == 0, f"haltere {' '.join(args)} failed:\n{out.stderr}"
        return out.stdout

    run.exe = exe
    return run
