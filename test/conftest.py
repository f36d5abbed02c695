"""Shared fixtures: one configuration and one solver per worker process (solves are the slow part).

Each is built once by a cached builder and handed out by a module-scoped fixture, so that the
modules' own module-scoped fixtures can use it."""

import functools
import threading
import time

import numpy as np
import pytest

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.problem import FaultState
from mav_replan_ros.core.scp.solver import SJTRSolver


@functools.cache
def _config():
    return load_config()


@functools.cache
def _solver():
    return SJTRSolver(_config())


@functools.cache
def _case_plans():
    cfg, solver = _config(), _solver()
    return {k: replan(cfg, case_fault(cfg, k), solver=solver) for k in sorted(cfg.cases)}


@pytest.fixture(scope="module")
def cfg():
    return _config()


@pytest.fixture(scope="module")
def solver():
    return _solver()


def case_fault(cfg, k: int) -> FaultState:
    c = cfg.cases[k]
    return FaultState(c.t_fail, c.r.copy(), c.v.copy(), c.m, c.eta, c.t_fail)


@pytest.fixture(scope="module")
def case_plans():
    """The four reference cases, solved once for all tests that inspect them."""
    return _case_plans()


def wait_until(condition, timeout: float, what: str, interval: float = 0.01) -> None:
    """Return once ``condition()`` holds, checking it every ``interval`` s; fail the test, naming
    ``what`` it waited for, when ``timeout`` s pass first."""
    deadline = time.monotonic() + timeout
    pause = threading.Event()  # never set: its wait is the pause between checks
    while not condition():
        left = deadline - time.monotonic()
        if left <= 0:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        pause.wait(min(interval, left))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def ctx():
    """An rclpy context of the test's own, on a domain id no other test of the run uses."""
    rclpy = pytest.importorskip("rclpy")
    from graph_rig import fresh_domain
    from rclpy.context import Context

    c = Context()
    c.domain = fresh_domain()
    rclpy.init(context=c, domain_id=c.domain)
    yield c
    rclpy.try_shutdown(context=c)
