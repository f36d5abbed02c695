"""package.xml declares every third-party import of the package: each module of ``mav_replan_ros``
is parsed (imports inside functions too), each top-level name outside the standard library is
mapped to its rosdep key, and that key must be a dependency in package.xml."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = "mav_replan_ros"
# import name -> rosdep key; a ROS package (rclpy, *_msgs, *_interfaces) is its own key
KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "clarabel": "python3-clarabel-pip",
    "threadpoolctl": "python3-threadpoolctl",
    "mcap": "python3-mcap-pip",
    "zstandard": "python3-zstandard",
    "mcap_ros2": "python3-mcap-ros2-support-pip",
    "matplotlib": "python3-matplotlib",
    "foxglove": "python3-foxglove-sdk-pip",
    "dask": "python3-dask",
    "pyarrow": "python3-pyarrow-pip",
    "torch": "python3-torch",
    "tqdm": "python3-tqdm",
}
RUN_KINDS = ("depend", "exec_depend")


def rosdep_key(name: str) -> str | None:
    """The package.xml key of top-level import ``name``; None for an import no rule knows."""
    if name in KEYS:
        return KEYS[name]
    if name == "rclpy" or name.endswith(("_msgs", "_interfaces")):
        return name
    return None


def third_party_imports(path: Path) -> set[str]:
    """Top-level names ``path`` imports, outside the standard library and the package itself."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != PKG}


def declared(manifest: Path, kinds: tuple[str, ...] = RUN_KINDS) -> set[str]:
    return {(e.text or "").strip() for kind in kinds for e in ET.parse(manifest).getroot().iter(kind)}


def undeclared(pkg_dir: Path, manifest: Path) -> list[str]:
    """One line per import whose key package.xml does not declare as a run dependency."""
    deps = declared(manifest)
    bad = []
    for path in sorted(pkg_dir.rglob("*.py")):
        for name in sorted(third_party_imports(path)):
            key = rosdep_key(name)
            if key is None:
                bad.append(f"{path.relative_to(pkg_dir.parent)}: import {name}: no rosdep key known (add it to KEYS)")
            elif key not in deps:
                bad.append(f"{path.relative_to(pkg_dir.parent)}: import {name}: package.xml does not declare {key}")
    return bad


def test_every_import_is_a_declared_dependency():
    assert undeclared(ROOT / PKG, ROOT / "package.xml") == []


def test_the_manifest_names_the_build_type_and_the_interfaces():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.findtext("name") == PKG and root.findtext("export/build_type") == "ament_python"
    assert "mav_replan_msgs" in declared(ROOT / "package.xml")  # colcon builds the interfaces first


@pytest.mark.parametrize(
    "source, missing",
    [
        ("import requests\n", "no rosdep key"),
        ("def f():\n    from scipy.optimize import brentq\n", "python3-scipy"),
        ("import tf2_msgs.msg\n", "tf2_msgs"),
    ],
)
def test_the_check_catches_an_undeclared_import(tmp_path, source, missing):
    (tmp_path / PKG).mkdir()
    (tmp_path / PKG / "x.py").write_text("import os\nimport numpy\nfrom . import y\n" + source)
    manifest = tmp_path / "package.xml"
    manifest.write_text(
        "<package format='3'><name>x</name><exec_depend>python3-numpy</exec_depend>"
        "<test_depend>python3-scipy</test_depend></package>"
    )
    bad = undeclared(tmp_path / PKG, manifest)
    assert len(bad) == 1 and missing in bad[0], bad
