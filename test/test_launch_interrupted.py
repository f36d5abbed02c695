"""A launch ended from outside: SIGTERM ends it as Ctrl-C does (its node processes ended, its key
folder removed, "interrupted" and status 130), and a launcher killed outright (SIGKILL, no
clean-up of its own) leaves no node process flying on: each is bound to the launcher's life."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import wait_until
from test_reliability import fresh_domain

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

pytestmark = pytest.mark.slow  # a launch's node processes start (a few seconds)

NODES = 5  # recorder, detector, scene, replanner, simulator


def _nodes_of(launcher: int) -> list[int]:
    """The node processes (``mav_replan_ros.ros.nodes.*``) the process ``launcher`` started (its
    children: whatever other launch shares their domain id)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if ppid == launcher and b"mav_replan_ros.ros.nodes." in (d / "cmdline").read_bytes():
                pids.append(int(d.name))
        except (OSError, IndexError, ValueError):  # (gone meanwhile)
            continue
    return pids


def _alive(pids: list[int]) -> list[int]:
    return [p for p in pids if Path(f"/proc/{p}").exists() and "Z" not in _state(p)]


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "Z"


def _launch(tmp_path, domain: int) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", TMPDIR=str(tmp_path))
    argv = [sys.executable, "-m", "mav_replan_ros.cli.main", "launch", "--scenario", "nofault", "--lockstep"]
    return subprocess.Popen(
        [*argv, "--out", str(tmp_path / "bags")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # (its own group: only the launcher is signalled)
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl(PR_SET_PDEATHSIG)")
def test_sigterm_ends_a_launch_with_its_clean_up(tmp_path):
    p = _launch(tmp_path, fresh_domain())
    wait_until(lambda: len(_nodes_of(p.pid)) >= NODES, 60.0, "the launch's node processes")
    nodes = _nodes_of(p.pid)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60.0)
    assert p.returncode == 130 and "mav-replan: interrupted" in err.decode(), err.decode()[-2000:]
    assert not list(tmp_path.glob("mav-replan-key-*"))  # the run's key is not left behind
    wait_until(lambda: not _alive(nodes), 30.0, "the node processes to end")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl(PR_SET_PDEATHSIG)")
def test_a_launcher_killed_outright_leaves_no_node_flying(tmp_path):
    p = _launch(tmp_path, fresh_domain())
    wait_until(lambda: len(_nodes_of(p.pid)) >= NODES, 60.0, "the launch's node processes")
    nodes = _nodes_of(p.pid)
    p.kill()
    p.communicate(timeout=30.0)
    wait_until(lambda: not _alive(nodes), 30.0, "the node processes to end with their launcher")
