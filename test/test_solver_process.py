"""The replanner's solver process: same answers as in-process, errors passed back, a dead or hung
child reported and replaced by the warm spare (no start-up in the loop), the wall limit counted
from the child's readiness, an abandoned solve's child replaced, no child left after close;
native output in the child, answers that arrive in pieces and answers that do not unpickle leave
the answer stream intact."""

import dataclasses
import os
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import case_fault
from solver_hooks import NativeNoise, Raises

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.runtime.frames import FrameReader, FrameWriter, frame
from mav_replan_ros.runtime.solver_process import SolverProcess, SolverUnavailable, solve_deadline

HERE = Path(__file__).resolve().parent


def answer_of(sp: SolverProcess, timeout: float = 60.0, each=lambda: None):
    """``sp.poll()`` until the submitted solve answers, calling ``each()`` after every empty poll
    and waiting on the active child's answer pipe in between; fails after ``timeout`` s (a stuck child)."""
    deadline = time.monotonic() + timeout
    while (plan := sp.poll()) is None:
        each()
        left = deadline - time.monotonic()
        if left <= 0:
            pytest.fail(f"the solver process gave no answer in {timeout:g} s")
        assert sp.active is not None  # only a child answers later than its submission
        sp.active.wait_readable(min(left, 0.05))
    return plan


@pytest.fixture(scope="module")
def child():
    with pytest.MonkeyPatch.context() as mp:  # the child unpickles solver_hooks' objects
        mp.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")])))
        sp = SolverProcess(None, {}, "neighbour", wall_timeout=60.0, wait_ready_s=60.0)
    yield sp
    sp.close()


def test_child_gives_the_in_process_answer(cfg, child):
    fs = case_fault(cfg, 2)
    here = SolverProcess(None, {}, "neighbour", wall_timeout=60.0, in_process=True).plan(fs)
    there = child.plan(fs)
    assert there.orbit_type == here.orbit_type == "B" and there.verified
    assert there.iterations == here.iterations
    assert np.allclose(there.final, here.final, rtol=0, atol=1e-9)


def test_input_errors_come_back_as_input_errors(cfg, child):
    bad = dataclasses.replace(case_fault(cfg, 2), m=-5.0)
    with pytest.raises(InputError):
        child.plan(bad)
    assert child.plan(case_fault(cfg, 1)).orbit_type == "A"  # and the child lives on


def test_dead_or_hung_child_is_reported_then_replaced_by_the_spare(cfg):
    import signal

    sp = SolverProcess(None, {}, "none", wall_timeout=60.0, wait_ready_s=60.0)
    try:
        assert sp.spare.wait_ready(60.0)
        first = sp.active.proc
        first.kill()  # died while idle: the next solve goes to the spare
        first.wait()
        assert sp.plan(case_fault(cfg, 4)).orbit_type == "D" and sp.restarts == 1
        assert sp.spare is not None and sp.spare.proc.poll() is None  # and a new spare is on its way
        assert sp.spare.wait_ready(60.0)
        hung, spare = sp.active.proc, sp.spare.proc
        os.kill(hung.pid, signal.SIGSTOP)  # hung: no answer within the wall limit
        sp.wall_timeout = 2.0
        t0 = time.monotonic()
        with pytest.raises(SolverUnavailable, match="no answer in 2 s"):
            sp.plan(case_fault(cfg, 4))
        assert 2.0 <= time.monotonic() - t0 < 5.0  # within the solve's own limit, no start-up added
        assert sp.restarts == 2 and hung.poll() is not None  # the hung child was killed
        assert sp.active.proc is spare and sp.active.ready_at is not None  # the ready spare took over: no start-up
        assert sp.plan(case_fault(cfg, 2)).orbit_type == "B"
    finally:
        procs = [c.proc for c in (sp.active, sp.spare) if c is not None]
        sp.close()
    assert all(p.poll() is not None for p in procs)  # closed: both children have exited


def test_the_wall_limit_counts_from_the_childs_readiness(cfg):
    """A solve submitted while its child still starts (held up here by SIGSTOP for longer than
    the limit) is not timed out by the start-up."""
    import signal
    import threading

    sp = SolverProcess(None, {}, "neighbour", wall_timeout=2.0, spare=False)  # no wait: submitted during start-up
    pid = sp.active.proc.pid
    os.kill(pid, signal.SIGSTOP)
    resume = threading.Timer(2.5, os.kill, (pid, signal.SIGCONT))
    try:
        t0 = time.monotonic()
        resume.start()
        plan = sp.plan(case_fault(cfg, 1))
        assert plan.orbit_type == "A" and sp.restarts == 0
        assert time.monotonic() - t0 > 2.5
        assert sp.startup_s > 2.0  # the wait for the child's start-up, told apart from the solve
        sp.plan(case_fault(cfg, 1))
        assert sp.startup_s == 0.0  # a ready child: no wait
    finally:
        resume.join()
        sp.close()


def test_an_abandoned_solve_hands_over_to_the_spare(cfg):
    sp = SolverProcess(None, {}, "none", wall_timeout=60.0, wait_ready_s=60.0)
    try:
        assert sp.spare.wait_ready(60.0)
        old, spare = sp.active.proc, sp.spare.proc
        sp.submit(case_fault(cfg, 3))
        sp.abandon()
        assert not sp.busy and sp.restarts == 1 and sp.active.proc is spare and old.wait(timeout=5) is not None
        assert sp.plan(case_fault(cfg, 1)).orbit_type == "A"  # the new solve, not the abandoned one's answer
    finally:
        sp.close()


def test_the_deadline_is_the_budget_plus_a_margin(cfg):
    assert 0.0 < solve_deadline(cfg.solver.time_budget) - cfg.solver.time_budget <= 1.0


def test_unknown_warm_start_fails_in_the_caller():
    with pytest.raises(ValueError, match="unknown warm start"):
        SolverProcess(None, {}, "oracle", wall_timeout=1.0)


def test_native_writes_to_stdout_do_not_reach_the_answers(cfg, child):
    fs = case_fault(cfg, 2)
    here = SolverProcess(None, {}, "neighbour", wall_timeout=60.0, in_process=True).plan(fs)
    noise = frame(("plan", "not the answer"))  # shaped like a message, written by C stdio and os.write
    there = child.plan(NativeNoise(fs, noise[:-1]))
    assert there.orbit_type == here.orbit_type == "B" and there.iterations == here.iterations
    assert np.allclose(there.final, here.final, rtol=0, atol=1e-9)
    assert child.plan(case_fault(cfg, 1)).orbit_type == "A"  # and the stream is still in step


def test_answers_that_do_not_pickle_or_unpickle_are_failed_solves(cfg, child):
    with pytest.raises(SolverUnavailable, match=r"could not be read \(TypeError"):
        child.plan(Raises("unreadable"), None)  # pickled in the child, TypeError in the parent
    with pytest.raises(SolverUnavailable, match=r"RuntimeError: holds a lock\) could not be passed back"):
        child.plan(Raises("unsendable"), None)  # does not pickle in the child
    restarts = child.restarts
    assert child.plan(case_fault(cfg, 1)).orbit_type == "A" and child.restarts == restarts  # the child lives on


def test_a_message_in_pieces_never_blocks_the_reader():
    r, w = os.pipe()
    reader = FrameReader(r)
    msg = frame(("plan", np.arange(2000.0)))  # 16 kB: more than a pipe writes atomically
    try:
        for a, b in [(0, 3), (3, 8), (8, len(msg) // 2), (len(msg) // 2, len(msg) - 1)]:
            os.write(w, msg[a:b])
            t0 = time.monotonic()
            assert reader.next() is None and time.monotonic() - t0 < 0.05
        os.write(w, msg[-1:] + msg[:5])  # the end of one message and the start of the next
        assert reader.next() == msg[8:] and reader.next() is None
        os.close(w)
        with pytest.raises(EOFError, match="mid-message, 5 bytes"):
            reader.next()
    finally:
        reader.close()


def test_poll_returns_at_once_while_an_answer_is_half_there(cfg):
    """The child's pipes swapped for the test's: a child stopped half-way through writing."""
    sp = SolverProcess(None, {}, "none", wall_timeout=60.0, spare=False)
    child = sp.active
    real = child.requests, child.answers
    req_r, req_w = os.pipe()
    ans_r, ans_w = os.pipe()
    child.requests, child.answers = FrameWriter(req_w), FrameReader(ans_r)
    child.ready_at = time.monotonic()
    try:
        fs = case_fault(cfg, 4)
        sp.submit(fs)
        assert (
            FrameReader(req_r).next() == frame((fs, None, {"progress": False, "warm_start": ""}))[8:]
        )  # the request, as the child reads it
        answer = frame(("plan", "the plan"))
        os.write(ans_w, answer[: len(answer) // 2])
        t0 = time.monotonic()
        assert sp.poll() is None and time.monotonic() - t0 < 0.05 and sp.busy
        os.write(ans_w, answer[len(answer) // 2 :])
        assert sp.poll() == "the plan" and not sp.busy
    finally:
        child.requests.close()
        child.answers.close()
        for fd in (req_r, ans_w):
            os.close(fd)
        child.requests, child.answers = real
        sp.close()


@pytest.mark.parametrize("in_process", [False, True])
def test_a_solve_asked_for_progress_reports_its_iterations(cfg, in_process):
    """The Replan action's feedback: each SCP iteration reported while the child solves, and a
    per-request warm start; a request without progress reports nothing; a bad name is refused here."""
    sp = SolverProcess(None, {}, "none", wall_timeout=60.0, spare=False, in_process=in_process, wait_ready_s=60.0)
    try:
        fs = case_fault(cfg, 2)
        sp.submit(fs, progress=True, warm_start="neighbour")
        seen = set()

        def note_progress():
            if sp.progress is not None:
                seen.add(sp.progress[0])

        plan = answer_of(sp, each=note_progress)
        last = sp.progress if in_process else sp.active.progress
        assert last is not None and last[0] == plan.iterations and np.isfinite(last[1:]).all()
        assert plan.extra["warm_start"]["method"] == "neighbour"  # this request's, not the process's "none"
        if not in_process:
            assert len(seen) >= 2  # reported while it ran, not only at the end
        sp.submit(fs)
        plan2 = answer_of(sp)
        assert sp.progress is None and plan2.extra["warm_start"]["method"] != "neighbour"
        with pytest.raises(InputError, match="unknown warm start"):
            sp.submit(fs, warm_start="magic")
    finally:
        sp.close()
