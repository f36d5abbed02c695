"""Shared fixtures: one configuration and one solver per session (solves are the slow part)."""
import numpy as np
import pytest

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.problem import FaultState
from mav_replan_ros.core.scp.solver import SJTRSolver


@pytest.fixture(scope="session")
def cfg():
    return load_config()


@pytest.fixture(scope="session")
def solver(cfg):
    return SJTRSolver(cfg)


def case_fault(cfg, k: int) -> FaultState:
    c = cfg.cases[k]
    return FaultState(c.t_fail, c.r.copy(), c.v.copy(), c.m, c.eta, c.t_fail)


@pytest.fixture(scope="session")
def case_plans(cfg, solver):
    """The four reference cases, solved once for all tests that inspect them."""
    return {k: replan(cfg, case_fault(cfg, k), solver=solver) for k in sorted(cfg.cases)}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
