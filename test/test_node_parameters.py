"""Node parameters: config/nodes/<node>.yaml in the ROS 2 params-file format,
every parameter declared with a descriptor, and rclpy itself refusing an out-of-range, wrongly
typed or read-only update through the set_parameters service; a bad value at start-up is one line
naming the parameter, exit status 2."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

import rclpy
from graph_rig import fresh_domain, key_file
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from mav_replan_ros.core.config.loader import default_config_dir, load_config
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START
from mav_replan_ros.ros import node_parameters as NP


@pytest.mark.parametrize("node", sorted(NP.NODES))
def test_each_params_file_declares_exactly_its_nodes_parameters(node):
    values = NP.defaults(node)
    assert set(values) == set(NP.NODES[node][1])
    for name, v in values.items():
        p = NP.NODES[node][1][name]
        assert p.description
        if p.range is not None:
            assert isinstance(v, (int, float)) and not isinstance(v, bool) and p.range[0] <= v <= p.range[1], name


def test_the_replanners_file_defers_the_cycle_to_guidance_yaml():
    values = NP.defaults("replanner")
    assert values["cadence_s"] == 0.0 and values["warm_start"] == ONBOARD_WARM_START


def test_a_params_file_with_an_undeclared_or_missing_key_is_refused(tmp_path):
    (tmp_path / "nodes").mkdir()
    text = NP.params_file("scene").read_text()
    (tmp_path / "nodes" / "scene.yaml").write_text(text.replace("ring_points", "ring_pointz"))
    with pytest.raises(InputError, match="undeclared ring_pointz; missing ring_points"):
        NP.defaults("scene", tmp_path)


@pytest.fixture
def replanner():
    """A replanner node (solver in process), configured, not yet in flight (a node in flight takes no
    parameter change: test_commands.py), and a client node, on one isolated context."""
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    node = ReplannerNode(context=ctx, solver_process=False, key_file=key_file("k"))
    node.trigger_configure()
    assert node.configured
    client = rclpy.create_node("param_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(client)
    srv = client.create_client(SetParameters, "/mav_replanner/set_parameters")
    assert srv.wait_for_service(timeout_sec=10.0)

    def set_(name, value):
        fut = srv.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
        ex.spin_until_future_complete(fut, timeout_sec=10.0)
        return fut.result().results[0]

    yield node, set_
    ex.shutdown()
    node.destroy_node()
    client.destroy_node()
    rclpy.shutdown(context=ctx)


def test_set_parameters_refuses_every_change_in_flight(replanner):
    """The cycle is read once at configure: an outside process cannot retune it (every replanner
    parameter is read-only), and a refused change leaves the cycle as guidance.yaml made it."""
    node, set_ = replanner
    burn_s = load_config().guidance.cadence.burn_s
    assert node.loop.cycle.params.cadence.burn_s == burn_s
    for name, value in [
        ("cadence_s", 10.0),
        ("lead_s", 5.0),
        ("expected_solve_s", 0.1),
        ("stale_after_s", 30.0),
        ("warm_start", "none"),
    ]:
        out = set_(name, value)
        assert not out.successful and "read-only" in out.reason, name
    out = set_("cadence_s", "fast")  # a string for a double
    assert not out.successful
    assert node.loop.cycle.params.cadence.burn_s == burn_s and node.loop.cycle.params.look_ahead.min_s == 2.0
    d = node.describe_parameter("cadence_s")
    assert d.floating_point_range[0].from_value == 0.0 and d.description and d.read_only
    node.trigger_activate()  # in flight: no parameter change is even considered
    out = set_("cadence_s", 20.0)
    assert not out.successful and "in flight" in out.reason and node.commands_refused == 1


@pytest.mark.parametrize(
    "arg, says",
    [("real_time_factor:=0.0", "out of range"), ("real_time_factr:=1.0", "unknown parameter(s) real_time_factr")],
)
def test_a_bad_value_at_start_up_is_one_line_naming_the_parameter(arg, says):
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run(
        check=False,
        args=[
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.simulator",
            "--ros-args",
            "--params-file",
            str(default_config_dir() / "nodes" / "simulator.yaml"),
            "-p",
            arg,
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert arg.split(":=")[0] in last and says in last and "Traceback" not in out.stderr
