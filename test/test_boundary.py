"""The numerical core imports no ROS: checked on the source, not by convention."""
import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[1] / "mav_replan_ros" / "core"


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_core_has_modules():
    assert len(list(CORE.glob("*.py"))) >= 8


def test_core_imports_no_ros():
    bad = []
    for path in CORE.glob("*.py"):
        for name in _imports(path):
            top = name.split(".")[0]
            if top in ("rclpy", "rosidl_runtime_py", "launch") or top.endswith("_msgs"):
                bad.append(f"{path.name}: {name}")
    assert bad == []
