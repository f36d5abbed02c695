"""R14: the package is ruff- and mypy-clean (configs: ``ruff.toml``, ``mypy.ini``), and no Python
file of the repository is over ``MAX_LINES`` lines."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SOURCES = ("mav_replan_ros", "test", "benchmarks", "examples", "scripts")
MAX_LINES = 400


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


def long_files(root: Path, limit: int = MAX_LINES) -> list[str]:
    """The Python files under ``root``'s source folders with more than ``limit`` lines, with their counts."""
    files = sorted(f for d in SOURCES for f in (root / d).rglob("*.py") if "__pycache__" not in f.parts)
    counts = ((f, len(f.read_text(encoding="utf-8").splitlines())) for f in files)
    return [f"{f.relative_to(root)}: {n} lines" for f, n in counts if n > limit]


def test_no_python_file_is_over_the_line_limit():
    assert long_files(ROOT) == []


def test_the_line_limit_check_names_a_long_file(tmp_path):
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "short.py").write_text("x = 1\n" * MAX_LINES)
    (tmp_path / "benchmarks" / "long.py").write_text("x = 1\n" * (MAX_LINES + 1))
    assert long_files(tmp_path) == [f"benchmarks/long.py: {MAX_LINES + 1} lines"]
