"""``launch`` and ``replay``: the ROS 2 graph on a scenario, and its recordings played back."""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..core.errors import InputError
from .report import replay_line


def cmd_launch(args) -> int:
    from ..ros.launch.graph import run
    from ..ros.launch.result import summary, verdict
    from ..ros.launch.scenario import GraphScenario
    from ..ros.names import check_namespace

    ns = check_namespace(args.namespace)  # before anything starts: a bad name is one line
    sc = GraphScenario.load(args.scenario)
    changes = {
        k: v
        for k, v in (
            ("real_time_factor", args.real_time_factor),
            ("compute_scale", args.compute_scale),
            ("lockstep", args.lockstep or None),
        )
        if v is not None
    }
    sc = sc.with_changes(**changes) if changes else sc
    res = run(
        sc,
        out_dir=args.out,
        single_process=args.single_process,
        executor=args.executor,
        foxglove_port=getattr(args, "foxglove", None),
        namespace=ns,
    )
    print(summary(res))
    if res.mcap and res.mcap.exists():
        from ..ros.bag.figures import flight_figure

        png = res.mcap.with_suffix(".png")
        try:
            flight_figure(res.mcap, png, sc.t_fail_s)
            print(f"figure:    {png}")
        except InputError as exc:  # a recording its recorder did not complete: the verdict still comes last
            print(f"figure:    none: {exc}")
    print(verdict(res))  # the last line: ok, or what failed (exit status 1)
    return 0 if res.ok else 1


def _replan_check(path: Path, args) -> int:
    """Re-solve every recorded plan with the current solver; status 1 if a decision differs."""
    from ..ros.bag.replay import replan_check

    try:
        rows = replan_check(path, args.config, args.warm_start)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if not rows:
        print(f"{path}: no replanned plan recorded")
        return 0
    for r in rows:
        print(replay_line(r))
    return 0 if all(r["same"] for r in rows) else 1


def cmd_replay(args) -> int:
    from ..ros.bag.bagio import check_recording

    path = check_recording(args.file)
    if not (args.rate > 0 and math.isfinite(args.rate)):
        raise InputError(f"--rate must be a positive finite number, got {args.rate:g}")
    if args.replan:
        return _replan_check(path, args)
    import rclpy

    from ..ros.bag.replay import republish

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    try:
        n = republish(path, rate=args.rate)
    finally:
        rclpy.try_shutdown()
    print(f"republished {n} messages from {path}")
    return 0
