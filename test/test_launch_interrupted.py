"""A launch ended from outside: SIGTERM ends it as Ctrl-C does (its node processes ended, its key
folder removed, "interrupted" and status 130), and a launcher killed outright (SIGKILL, no
clean-up of its own) leaves no node process flying on: each is bound to the launcher's life
(runtime/parent_death.py; a node that logs would also end on its dead launcher's pipe, so the
mechanism is tested on a quiet child of its own)."""

import contextlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import wait_until
from graph_rig import fresh_domain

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


@contextlib.contextmanager
def _launched(tmp_path):
    """A launch of its own (no fault, lockstep). On the way out the launcher and the node
    processes it started are killed, should any be left (a failed test leaves none flying): what a
    test asserts of them it asserts inside the block."""
    p = _launch(tmp_path, fresh_domain())
    try:
        yield p
    finally:
        nodes = _nodes_of(p.pid)
        if p.poll() is None:
            p.kill()
            p.communicate()
        for pid in _alive(nodes):
            os.kill(pid, signal.SIGKILL)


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
    with _launched(tmp_path) as p:
        wait_until(lambda: len(_nodes_of(p.pid)) >= NODES, 60.0, "the launch's node processes")
        nodes = _nodes_of(p.pid)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60.0)
        assert p.returncode == 130 and "mav-replan: interrupted" in err.decode(), err.decode()[-2000:]
        assert not list(tmp_path.glob("mav-replan-key-*"))  # the run's key is not left behind
        wait_until(lambda: not _alive(nodes), 30.0, "the node processes to end")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl(PR_SET_PDEATHSIG)")
def test_a_launcher_killed_outright_leaves_no_node_flying(tmp_path):
    with _launched(tmp_path) as p:
        wait_until(lambda: len(_nodes_of(p.pid)) >= NODES, 60.0, "the launch's node processes")
        nodes = _nodes_of(p.pid)
        p.kill()
        p.communicate(timeout=30.0)
        wait_until(lambda: not _alive(nodes), 30.0, "the node processes to end with their launcher")


_QUIET_CHILD = """
import os, signal, sys
from mav_replan_ros.runtime.parent_death import die_with_parent
assert die_with_parent(int(sys.argv[1]), signal.SIGTERM)
print(os.getpid(), flush=True)
signal.sigwait([signal.SIGUSR1])  # quiet: it writes nothing a dead parent's pipe could end it by
"""
_PARENT = """
import subprocess, sys, os
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid())], stdout=subprocess.PIPE, text=True)
print(child.stdout.readline().strip(), flush=True)
child.wait()
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl(PR_SET_PDEATHSIG)")
def test_a_process_bound_to_its_parent_ends_when_the_parent_is_killed():
    """The mechanism itself, on a child that neither logs nor reads (a node process waiting for a
    transition is such a one): nothing but the parent's death can end it."""
    parent = subprocess.Popen(
        [sys.executable, "-c", _PARENT, _QUIET_CHILD], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        child = int(parent.stdout.readline())
        assert _alive([child])
        parent.kill()
        parent.wait(timeout=30.0)
        wait_until(lambda: not _alive([child]), 30.0, "the child to end with its parent")
    finally:
        if parent.poll() is None:
            parent.kill()


def test_a_node_whose_launcher_has_ended_exits_at_once():
    env = dict(os.environ, MAV_LAUNCHER_PID="1", ROS_DOMAIN_ID=str(fresh_domain()))  # pid 1 is not its parent
    r = subprocess.run(
        [sys.executable, "-m", "mav_replan_ros.ros.nodes.detector"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert r.returncode == 1 and "its launcher 1 has ended" in r.stderr and "Traceback" not in r.stderr, r.stderr
