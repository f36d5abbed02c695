"""The run's key lives only where it is used: the launcher writes it to a 0600 file in a private
directory for the launch's duration and hands the nodes the file's path; no node parameter and no
launched process's environment holds the key, and a key file anyone else could read is refused."""

import os
import stat
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.ros.provenance import key_file, new_key, run_key

KEY = new_key()


def test_the_key_file_is_private_and_removed():
    with key_file(KEY) as path:
        assert stat.S_IMODE(path.stat().st_mode) == 0o600 and stat.S_IMODE(path.parent.stat().st_mode) == 0o700
        assert path.stat().st_uid == os.geteuid() and run_key(path) == KEY.encode()
    assert not path.exists() and not path.parent.exists()
    assert run_key("") == b""


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: (p.write_text(KEY), p.chmod(0o644)), "readable by it only (mode 0644"),
        (lambda p: (p.write_text(KEY), p.chmod(0o640)), "readable by it only (mode 0640"),
        (lambda p: p.mkdir(mode=0o700), "not a regular file"),
        (lambda p: None, "No such file or directory"),
        (lambda p: (p.write_text("  \n"), p.chmod(0o600)), "empty"),
        (
            lambda p: (
                (p.parent / "real").write_text(KEY),
                (p.parent / "real").chmod(0o600),
                p.symlink_to(p.parent / "real"),
            ),
            "symbolic links",
        ),
    ],
    ids=["world-readable", "group-readable", "directory", "missing", "empty", "symlink"],
)
def test_a_key_file_that_is_not_private_is_refused_with_one_line(tmp_path, make, message):
    path = tmp_path / "run.key"
    make(path)
    with pytest.raises(InputError, match="key file") as err:
        run_key(path)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert KEY not in str(err.value)


def test_a_fifo_key_file_is_refused_without_blocking(tmp_path):
    path = tmp_path / "run.key"
    os.mkfifo(path, 0o600)
    with pytest.raises(InputError, match="not a regular file"):
        run_key(path)


def test_no_parameter_of_any_node_holds_the_key(tmp_path):
    import rclpy
    from graph_rig import fresh_domain
    from rclpy.context import Context

    from mav_replan_ros.ros.nodes.detector import DetectorNode
    from mav_replan_ros.ros.nodes.recorder import RecorderNode
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.nodes.scene import SceneNode
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    nodes = []
    try:
        with key_file(KEY) as path:
            for cls in (SimulatorNode, DetectorNode, ReplannerNode, SceneNode):
                nodes.append(cls(context=ctx, key_file=str(path)))
                assert nodes[-1].key == KEY.encode()  # read once, at construction
                with pytest.raises(
                    InputError, match="unknown parameter.*plan_key"
                ):  # no parameter takes the key itself
                    cls(context=ctx, plan_key=KEY)
            nodes.append(RecorderNode(context=ctx, output=str(tmp_path / "r.mcap")))
        for node in nodes:
            values = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}  # every parameter
            assert "key_file" in values or isinstance(node, RecorderNode)
            assert not any(KEY in str(v) for v in values.values()), (node.get_name(), values)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize(
    "record, started",
    [
        (True, {"recorder", "detector", "scene", "replanner", "simulator"}),
        (False, {"detector", "replanner", "simulator"}),  # headless: no recording, no view
    ],
    ids=["recorded", "headless"],
)
def test_the_launched_processes_get_the_key_files_path_not_the_key(tmp_path, monkeypatch, record, started):
    """The launcher's processes (stand-ins that exit at once: the launch then fails fast): their
    environment and command line hold no key; the key file exists, 0600, while they run, and is
    gone after the launch."""
    from graph_rig import fresh_domain

    from mav_replan_ros.ros.launch import graph, launchers
    from mav_replan_ros.ros.launch.parameters import ros_args
    from mav_replan_ros.ros.launch.scenario import GraphScenario

    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
    monkeypatch.setattr(graph, "new_key", lambda: KEY)
    seen = {}

    def stand_in(name, params, env, *ns):
        path = params.get("key_file")
        seen[name] = (
            params,
            env,
            path,
            path is not None and stat.S_IMODE(os.stat(path).st_mode) == 0o600 and run_key(path) == KEY.encode(),
        )
        return subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"], env=env)

    monkeypatch.setattr(launchers, "node_process", stand_in)
    sc = GraphScenario(name="t-keyfile", fault=None, warm_start="none", max_wall_s=60.0)
    r = graph.run(sc, out_dir=tmp_path, record=record)
    assert r.node_failures and not r.ok
    assert set(seen) == started
    for name, (params, env, path, private) in seen.items():
        if name == "recorder":  # it signs and verifies nothing: no key file
            assert path is None
            continue
        assert private, (name, path)
        assert not any(KEY in v for v in env.values()), name
        assert not any(KEY in a for a in ros_args(params))
        assert not os.path.exists(path) and not os.path.exists(os.path.dirname(path))  # removed with the launch
    assert not any(KEY in v for v in os.environ.values())  # nor in the launcher's own
