"""The layers, enforced on the source: every import (relative ones resolved) must point down.

Package layers, lowest first. A module may import its own layer and those below it:

- ``core.errors``, ``core.config``: the exceptions and the validated YAML;
- ``core.model``: dynamics, atmosphere, orbit elements (eq. 2-5, 8-12);
- ``core.mcpi``: Chebyshev operators and the Picard fixed point (eq. 17-26);
- ``core.scp``: the SCP engine (P5 and the baseline's subproblems);
- ``core.planning``: guesses, verification, the plan contract, the baseline scheme;
- ``core.flight``: simulation, detection, guidance, the ROS-free closed loop.

Outside the core: ``runtime`` (the solver child process) and ``studies`` (datasets, training,
Monte Carlo) may import the core but never ROS; ``ros`` may import the core and ``runtime``; only
``cli`` imports everything. No layer imports ``cli``.

The core is numpy and scipy: it imports none of ``HEAVY`` (the studies' and the plots' packages).
No two modules of the package import each other, directly or around a loop, counting the imports
inside functions too: the module graph has no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG_DIR = Path(__file__).resolve().parents[1] / "mav_replan_ros"
PKG = "mav_replan_ros"
CORE_ORDER = ["core.errors", "core.config", "core.model", "core.mcpi", "core.scp", "core.planning", "core.flight"]
ROS_PREFIXES = ("rcl", "ros", "launch", "ament", "rosidl", "builtin_interfaces", "mcap_ros2", "rmw")
# what each top-level part of the package may import from the package
ALLOWED = {
    "core": {"core"},
    "runtime": {"core", "runtime"},
    "studies": {"core", "runtime", "studies"},
    "ros": {"core", "runtime", "ros"},
    "cli": {"core", "runtime", "studies", "ros", "cli"},
}
NO_ROS = ("core", "runtime", "studies")
HEAVY = ("dask", "distributed", "torch", "matplotlib", "pyarrow", "tqdm")  # none under core


def _module_name(path: Path, root: Path = PKG_DIR) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, root: Path = PKG_DIR) -> list[str]:
    """Absolute names of everything ``path`` imports, relative imports resolved."""
    mod = _module_name(path, root)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                if not base:
                    raise AssertionError(f"{path}: relative import beyond the top-level package")
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            out.append(stem)
            out += [f"{stem}.{a.name}" for a in node.names]  # `from . import x` names a module
    return out


def _layer_of(inner: str) -> tuple[str, int | None]:
    """('core', rank) for a core module, (top, None) for the rest; inner has no package prefix."""
    top = inner.split(".")[0]
    if top != "core":
        return top, None
    for rank, name in enumerate(CORE_ORDER):
        if inner == name or inner.startswith(name + "."):
            return "core", rank
    return "core", None  # core/__init__ itself


def violations(path: Path, root: Path = PKG_DIR) -> list[str]:
    mod = _module_name(path, root)[len(PKG) + 1 :]
    top, rank = _layer_of(mod)
    bad = []
    for name in imports_of(path, root):
        first = name.split(".")[0]
        if top in NO_ROS and (first.startswith(ROS_PREFIXES) or first.endswith("_msgs")):
            bad.append(f"{mod} imports ROS ({name})")
        if top == "core" and first in HEAVY:
            bad.append(f"{mod} imports {first} (the core is numpy and scipy)")
        if not name.startswith(PKG + "."):
            continue
        inner = name[len(PKG) + 1 :]
        other_top, other_rank = _layer_of(inner)
        if other_top not in ALLOWED.get(top, set()):
            bad.append(f"{mod} imports {inner} ({top} may not import {other_top})")
        elif top == "core" and rank is not None and other_rank is not None and other_rank > rank:
            bad.append(f"{mod} imports {inner} (a higher core layer)")
    return bad


def dynamic_imports(path: Path) -> list[str]:
    """Imports the AST walk cannot resolve: importlib.import_module and __import__ calls."""
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            if name in ("import_module", "__import__"):
                bad.append(f"{path.name}:{node.lineno}: {name}()")
    return bad


def _sources(root: Path = PKG_DIR) -> list[Path]:
    return sorted(root.rglob("*.py"))


def module_graph(root: Path = PKG_DIR) -> dict[str, set[str]]:
    """Each module of the package to the package's modules it imports (anywhere in it, functions
    included): an imported name resolves to the longest module name it starts with."""
    paths = {_module_name(p, root): p for p in _sources(root)}
    graph: dict[str, set[str]] = {}
    for mod, path in paths.items():
        graph[mod] = set()
        for name in imports_of(path, root):
            parts = name.split(".")
            target = next((t for t in (".".join(parts[:k]) for k in range(len(parts), 0, -1)) if t in paths), None)
            if target is not None and target != mod:
                graph[mod].add(target)
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_package_inits_import_nothing():
    """An ``__init__`` re-export would let a module reach across layers by a name."""
    inits = [p for p in _sources() if p.name == "__init__.py"]
    assert [
        str(p)
        for p in inits
        if any(isinstance(n, ast.Import | ast.ImportFrom) for n in ast.walk(ast.parse(p.read_text())))
    ] == []


def test_no_dynamic_imports():
    assert [v for p in _sources() for v in dynamic_imports(p)] == []


def test_every_module_is_in_a_known_layer():
    for path in _sources():
        mod = _module_name(path)[len(PKG) + 1 :]
        if not mod:
            continue
        top, rank = _layer_of(mod)
        assert top in ALLOWED, f"{path}: not in a layer"
        if top == "core" and mod != "core":
            assert rank is not None, f"{path}: core module outside the declared core layers"


def test_imports_point_down():
    bad = [v for path in _sources() for v in violations(path)]
    assert bad == []


def test_no_import_cycles():
    cycles = import_cycles(module_graph())
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_check_catches_a_cycle_through_a_function(tmp_path):
    pkg = tmp_path / PKG / "core/planning"
    pkg.mkdir(parents=True)
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("from . import c\n")
    (pkg / "c.py").write_text("def g():\n    from .a import f\n")
    (pkg / "d.py").write_text("from .a import f\n")
    assert import_cycles(module_graph(tmp_path / PKG)) == [[f"{PKG}.core.planning.{m}" for m in "abc"]]


def test_the_cycle_check_passes_imports_that_only_point_one_way(tmp_path):
    pkg = tmp_path / PKG / "core/planning"
    pkg.mkdir(parents=True)
    (pkg / "a.py").write_text("from .b import f\nfrom . import c\n")
    (pkg / "b.py").write_text("from .c import g\n")
    (pkg / "c.py").write_text("import numpy\n")
    assert import_cycles(module_graph(tmp_path / PKG)) == []


@pytest.mark.parametrize(
    "where, source",
    [
        ("core/model/x.py", "from ...ros import conversions\n"),
        ("core/model/x.py", "from ..scp.solver import SJTRSolver\n"),
        ("core/mcpi/x.py", "from ...cli import main\n"),
        ("studies/x.py", "import rclpy\n"),
        ("runtime/x.py", "from ..studies import dataset\n"),
        ("core/model/x.py", "from .. import flight\n"),
        ("core/mcpi/x.py", "def f():\n    from ..scp import solver\n"),
        ("core/scp/x.py", "import mav_replan_ros.ros.conversions as cv\n"),
        ("studies/x.py", "from .. import ros\n"),
        ("studies/x.py", "import launch_ros\n"),
        ("runtime/x.py", "from ament_index_python.packages import get_package_share_directory\n"),
        ("core/flight/x.py", "import rosbag2_py\n"),
        ("core/flight/x.py", "import matplotlib.pyplot as plt\n"),
        ("core/scp/x.py", "def f():\n    import torch\n"),
        ("core/planning/x.py", "from tqdm import tqdm\n"),
        ("core/model/x.py", "import dask.array as da\n"),
        ("core/flight/x.py", "from distributed import Client\n"),
        ("core/config/x.py", "import pyarrow.parquet as pq\n"),
    ],
)
def test_the_check_catches_imports_across_layers(tmp_path, where, source):
    fake = tmp_path / PKG / where
    fake.parent.mkdir(parents=True)
    fake.write_text(source)
    assert violations(fake, tmp_path / PKG) != []


def test_the_check_passes_a_downward_relative_import(tmp_path):
    fake = tmp_path / PKG / "core/scp/x.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("from ..model.dynamics import Model\nfrom . import terminal\n")
    assert violations(fake, tmp_path / PKG) == []
