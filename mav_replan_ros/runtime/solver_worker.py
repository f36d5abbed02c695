"""The child side of :mod:`.solver_process`: the solver child's loop (:func:`_child`, run by
``python -c``), the replanner it builds (:func:`build_replanner`), one request's answer
(:func:`solve_request`, also what an in-process solver runs) and the answers it sends back.

The parent side (:class:`~.solver_process.SolverProcess`, :class:`~.solver_process.SolverChild`)
starts the child, writes its requests and reads its answers.
"""

from __future__ import annotations

import functools
import json
import os
import pickle
import signal
from typing import Any, BinaryIO

from ..core.planning.warmstart import make_warm_start
from .frames import frame, read_frame
from .parent_death import die_with_parent


class SolverUnavailable(RuntimeError):
    """The solver process died, did not answer in time, or its answer could not be passed back."""


@functools.cache
def _warm_start(name: str):
    """A request's warm start by name, built once per process (its tables are read from disk)."""
    return make_warm_start(name)


def solve_request(rp, fault, previous, options: dict, report) -> tuple[str, Any]:
    """One request's answer on the replanner ``rp``: ``("plan", plan)`` or ``("error", exc)``.
    ``options``: ``progress`` (call ``report((iteration, merit, radius_u, radius_t_s))`` after each
    SCP iteration), ``warm_start`` (a :func:`make_warm_start` name for this request only)."""
    try:
        warm_start = _warm_start(options["warm_start"]) if options.get("warm_start") else None
        progress = (
            (lambda rec, n: report((n, float(rec.merit), float(rec.radius_u), float(rec.radius_t_s))))
            if options.get("progress")
            else None
        )
        return ("plan", rp.plan(fault, previous, warm_start=warm_start, on_iteration=progress))
    except Exception as exc:  # noqa: BLE001 - handed to the caller, which decides
        return ("error", exc)


def build_replanner(config_dir: str | None, changes: dict, warm_start: str):
    """The replanner a solver runs: the configuration in ``config_dir`` (None: the shipped one)
    with the solver ``changes``, and the warm start named ``warm_start``."""
    from ..core.config.params import load_config
    from ..core.flight.replanner import Replanner

    cfg = load_config(config_dir or None)
    if changes:
        cfg = cfg.with_solver(**changes)
    return Replanner(cfg, warm_start=make_warm_start(warm_start))


def _answer(fh: BinaryIO, kind: str, value: Any) -> None:
    """Send one answer; one that does not pickle goes as a :class:`SolverUnavailable` saying why."""
    try:
        data = frame((kind, value))
    except Exception as exc:  # noqa: BLE001 - pickling runs any class's code, which may raise anything
        why = (
            f"the solver's {kind} ({type(value).__name__}: {value}) could not be passed back "
            f"({type(exc).__name__}: {exc})"
        )
        data = frame(("error", SolverUnavailable(why)))
    fh.write(data)
    fh.flush()


def _child(argv: list[str]) -> int:
    """The child's loop: ``argv`` is the JSON of the solver arguments, the request pipe's and
    the answer pipe's file descriptors."""
    if not die_with_parent(int(os.environ.get("MAV_SOLVER_PARENT", "0")), signal.SIGKILL):
        return 1
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C goes to the node, which closes our requests
    from .threads import pin_threads

    pin_threads()
    args = json.loads(argv[0])
    with os.fdopen(int(argv[1]), "rb") as requests, os.fdopen(int(argv[2]), "wb") as answers:
        rp = build_replanner(args["config_dir"], args["changes"], args["warm_start"])
        _answer(answers, "ready", None)
        while True:
            try:
                payload = read_frame(requests)
            except EOFError:
                return 0
            try:
                fault, previous, options = pickle.loads(payload)
            except Exception as exc:  # noqa: BLE001 - handed to the caller, which decides
                _answer(answers, "error", exc)
                continue
            _answer(answers, *solve_request(rp, fault, previous, options, lambda p: _answer(answers, "progress", p)))
