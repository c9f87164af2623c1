"""Shared fixtures: the CLI binary (for the CLI-agreement tests) and scratch dirs."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _cli():
    env = os.environ.get("PABOC_BIN")
    if env:
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for profile in ("debug", "release"):
        p = target / profile / "paboc"
        if p.exists():
            return str(p)
    return shutil.which("paboc")


@pytest.fixture(scope="session")
def cli():
    """Path of the `paboc` binary; the test fails (not skips) when it is missing,
    since .ci/run builds it before pytest."""
    path = _cli()
    assert path, "paboc binary not found: build it (cargo build -p paboc-cli) or set PABOC_BIN"
    return path


@pytest.fixture(scope="session")
def run_cli(cli):
    def _run(*args, check=True):
        r = subprocess.run([cli, *args], capture_output=True, text=True)
        if check:
            assert r.returncode == 0, r.stderr
        return r

    return _run
