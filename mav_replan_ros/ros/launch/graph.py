"""``mav-replan launch``: the whole graph on one scenario, then a summary and a flight figure.

Separate processes by default (each node its own console entry), or all nodes in one process on one
executor (``--single-process``). Each run gets its own ROS domain id (unless
ROS_DOMAIN_ID is set) and discovers on localhost only. The run's key is in a file of its own for
the launch's duration (``provenance.key_file``); the nodes get its path, never the key.

The parts: :mod:`.scenario` (what to fly), :mod:`.result` (what was seen), :mod:`.monitor` (the
launcher's node), :mod:`.environment`, :mod:`.parameters` and :mod:`.launchers`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from ...core.errors import InputError
from ..foxglove_live import check_port, layout_for
from ..names import ROOT, check_namespace, token
from ..provenance import key_file, new_key
from .environment import adopt, isolated_env
from .launchers import run_multi, run_single
from .parameters import node_parameters
from .result import RunResult
from .scenario import GraphScenario


def run(
    sc: GraphScenario,
    out_dir: str | os.PathLike = "bags",
    single_process: bool = False,
    record: bool = True,
    executor: str = "events",
    foxglove_port: int | None = None,
    namespace: str = "",
) -> RunResult:
    """Run the scenario through the graph: separate processes, or all nodes in this process on
    one ``executor`` ("events": rclpy's EventsExecutor; "multi-threaded": MultiThreadedExecutor).
    ``foxglove_port`` (None: none; 0: any free port) serves the recorded topics live on a
    Foxglove WebSocket server on localhost (``ros/foxglove_live.py``; needs foxglove-sdk).
    ``record`` False (a headless run: the tests') starts neither the recorder nor the scene, whose
    geometry only the recording and its live view read. ``namespace`` ("": the root) runs every
    node, the monitor and the recorder under ``/NS``, with the namespace's own clock
    (``ros/names.py``); the recording's name starts with it, and the Foxglove layout for it is
    written beside the recording (``<run>.layout.json``).

    Measured here, one process at rtf 20 and 10 Hz samples: the multi-threaded executor kept
    about 4 sim s per wall s, the events executor the full 20 (its dispatch is C++). No callback
    of the graph blocks (the replanner's solve runs in its own process), so one thread is enough.
    """
    ns = check_namespace(namespace)
    if executor not in ("events", "multi-threaded"):
        raise InputError(f"unknown executor {executor!r} (events or multi-threaded)")
    if foxglove_port is not None:
        check_port(foxglove_port)
        if not record:
            raise InputError("--foxglove serves what the recorder records: it needs the recording")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    prefix = f"{token(ns)}-" if token(ns) else ""
    mcap = out / f"{prefix}{sc.name}-{stamp}-{os.getpid()}.mcap" if record else None
    env = isolated_env()
    adopt(env)
    result = RunResult(sc, mcap, namespace=ns)
    if mcap is not None and ns != ROOT:  # the Foxglove layout, its topics in the namespace
        result.layout = mcap.with_suffix(".layout.json")
        result.layout.write_text(layout_for(ns))
    key = new_key()  # this run's key: only its replanner's plans are flown, its detector's fault events acted on
    with key_file(key) as path:
        params = node_parameters(sc, mcap or out / "unused.mcap", path)
        if foxglove_port is not None:
            params["recorder"]["foxglove_port"] = int(foxglove_port)
        t0 = time.perf_counter()
        if single_process:
            run_single(sc, params, result, record, executor, key.encode(), ns)
        else:
            run_multi(sc, params, result, record, env, key.encode(), ns)
        result.wall_s = time.perf_counter() - t0
    return result
