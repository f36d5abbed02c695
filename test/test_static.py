"""R14: the package is ruff- and mypy-clean (configs: ``ruff.toml``, ``mypy.ini``)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _run(tool: str, *args: str) -> subprocess.CompletedProcess:
    exe = BIN / tool
    if not exe.exists():
        pytest.fail(f"{tool} is not installed in {BIN}; run scripts/setup.sh")
    return subprocess.run([str(exe), *args], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)


def test_ruff_clean():
    r = _run("ruff", "check", "mav_replan_ros", "test", "benchmarks", "examples")
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_formatted():
    r = _run("ruff", "format", "--check", "mav_replan_ros", "test", "benchmarks", "examples")
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_clean():
    r = _run("mypy")
    assert r.returncode == 0, r.stdout + r.stderr
