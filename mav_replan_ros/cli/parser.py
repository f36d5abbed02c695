"""The argument declarations of ``mav-replan``: one function per sub-command, and the range
checks argparse cannot express. A usage mistake is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import math
import os

from .graph_commands import cmd_launch, cmd_replay
from .planning_commands import cmd_bench, cmd_compare, cmd_nominal, cmd_solve
from .study_commands import cmd_dataset, cmd_evaluate, cmd_montecarlo, cmd_train


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line on stderr (and exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _finite(text: str) -> float:
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(val):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return val


def _solver_options(sp) -> None:
    sp.add_argument("--max-iterations", type=int, metavar="N", help="SCP iteration cap")
    sp.add_argument("--time-budget", type=_finite, metavar="SECONDS", help="wall-time budget of one solve")
    sp.add_argument("--linearisation", choices=("exact", "frozen"), help="sensitivity of the Picard fixed point")


def _add_solve(sub) -> None:
    s = sub.add_parser("solve", help="replan one fault")
    s.add_argument("--case", type=int, help="a reference fault case of the paper (1-4)")
    s.add_argument("--t-fail", type=_finite, metavar="SECONDS", help="fault time on the nominal ascent")
    s.add_argument("--eta", type=_finite, metavar="FRACTION", help="remaining stage-1 thrust fraction, [0, 1]")
    s.add_argument("--state-file", metavar="FILE", help="JSON with t_s, r_m, v_mps, m_kg, eta")
    s.add_argument("--json", action="store_true", help="print the plan contract as JSON")
    s.add_argument(
        "--method",
        choices=("sjtr", "general"),
        default="sjtr",
        help="SJTR (default) or the multi-step downgrade baseline",
    )
    s.add_argument(
        "--warm-start",
        choices=("none", "network", "neighbour", "onboard"),
        default="none",
        help="initial guess: cold (default), the paper's network (times), the neighbour fit over the nearest solved "
        "faults (times and controls), or onboard: the one the replanner node uses",
    )
    s.add_argument("--model", metavar="FILE", help="warm-start network (default: the shipped one)")
    s.add_argument("--neighbours", metavar="FILE", help="neighbour table (default: the shipped one)")
    _solver_options(s)
    s.set_defaults(func=cmd_solve)


def _add_compare(sub) -> None:
    c = sub.add_parser("compare", help="general (downgrade) method vs SJTR on the same faults, paper Tables 3-6")
    c.add_argument("--t-fail", type=_finite, metavar="SECONDS", help="one fault on the nominal ascent (with --eta)")
    c.add_argument("--eta", type=_finite, metavar="FRACTION")
    c.add_argument(
        "--n",
        type=int,
        help="a random sample of N faults (t_fail uniform over [0, burn-out], eta over dispersions.yaml's "
        "faults.eta_range)",
    )
    c.add_argument("--seed", type=int, default=0, help="seed of the random sample (default 0)")
    c.add_argument("--markdown", metavar="FILE", help="also write the tables as Markdown")
    c.add_argument("--csv", metavar="FILE", help="also write one CSV row per fault")
    _solver_options(c)
    c.set_defaults(func=cmd_compare)


def _add_bench(sub) -> None:
    b = sub.add_parser("bench", help="solve the four reference cases and print timings")
    b.add_argument("--repeat", type=int, default=3, help="runs per case; the median time is shown (default 3)")
    b.add_argument("--json", action="store_true")
    _solver_options(b)
    b.set_defaults(func=cmd_bench)


def _add_dataset(sub) -> None:
    d = sub.add_parser("dataset", help="SJTR over random faults on Dask, as resumable Parquet shards")
    d.add_argument("--n", type=int, required=True, help="number of faults")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", required=True, metavar="DIR")
    d.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local worker processes (default: one per core)"
    )
    d.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler instead of a local cluster")
    d.add_argument("--shard-size", type=int, default=50, help="faults per shard, the unit of resumption (default 50)")
    _state_dispersion_option(d)
    d.set_defaults(func=cmd_dataset)


def _add_train(sub) -> None:
    t = sub.add_parser("train", help="train the warm-start network (torch) on a dataset")
    t.add_argument("--data", required=True, metavar="DIR")
    t.add_argument("--out", required=True, metavar="MODEL", help="the .npz model to write")
    t.add_argument("--neighbours-out", metavar="FILE", help="also write the nearest-neighbour warm-start table")
    t.add_argument("--figure", metavar="PNG", help="prediction-error histograms of the test split")
    t.add_argument("--epochs", type=int, default=50)
    t.add_argument("--seed", type=int, default=0)
    t.set_defaults(func=cmd_train)


def _add_evaluate(sub) -> None:
    e = sub.add_parser("evaluate", help="cold vs warm-started SJTR on N random faults (Dask), orbit-type map")
    e.add_argument("--n", type=int, required=True)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--out", required=True, metavar="DIR", help="result shards, summary and figure go here (resumable)")
    e.add_argument("--variants", default="cold,network,neighbour", help="comma list of cold, network, neighbour")
    e.add_argument(
        "--baseline", type=int, default=0, metavar="K", help="also run the multi-step baseline on the first K faults"
    )
    e.add_argument("--model", metavar="FILE")
    e.add_argument("--neighbours", metavar="FILE")
    e.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    e.add_argument("--scheduler", metavar="ADDRESS")
    e.add_argument("--shard-size", type=int, default=25)
    e.add_argument(
        "--reference",
        metavar="DIR",
        help="another evaluate run on the same faults (e.g. N = 100 by --config): orbit-type agreement with its cold "
        "start",
    )
    _state_dispersion_option(e)
    e.set_defaults(func=cmd_evaluate)


def _state_dispersion_option(p) -> None:
    p.add_argument(
        "--state-dispersion",
        default="0,0,0",
        metavar="SIGMA_R_M,SIGMA_V_MPS,SIGMA_M_KG",
        help="1-sigma errors added to each fault state (seeded per fault), e.g. 300,3,0.5",
    )


def _add_montecarlo(sub) -> None:
    mc = sub.add_parser(
        "montecarlo",
        help="dispersed flights with random faults, closed or open loop, on Dask: reached orbits per decision, figures",
    )
    mc.add_argument("--n", type=int, required=True, help="number of flights")
    mc.add_argument("--seed", type=int, default=0, help="flight i draws its dispersion, fault and noise from (seed, i)")
    mc.add_argument(
        "--faults",
        choices=("random", "none"),
        default="random",
        help="a random fault profile per flight (default), or none",
    )
    mc.add_argument(
        "--guidance",
        choices=("closed", "open"),
        default="closed",
        help="the guidance cycle (default), or one replan plus one refinement",
    )
    mc.add_argument(
        "--dispersions",
        default="default",
        metavar="default|none|FILE",
        help="the truth model's dispersions: config/dispersions.yaml (default), none, or a YAML file",
    )
    mc.add_argument(
        "--out",
        default="datasets/montecarlo",
        metavar="DIR",
        help="runs go to DIR/<guidance>-<faults>-<dispersions>/ (resumable), figures to DIR (default "
        "datasets/montecarlo)",
    )
    mc.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local worker processes (default: one per core)"
    )
    mc.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler instead of a local cluster")
    mc.add_argument("--shard-size", type=int, default=10, help="flights per shard, the unit of resumption (default 10)")
    mc.add_argument("--json", action="store_true", help="print {summary, flights} as one JSON object")
    mc.add_argument(
        "--ceiling",
        action="store_true",
        help="also each flight's ceiling: the best orbit type reachable with its draws and fault known (a run of its "
        "own: its folder refuses records without it)",
    )
    mc.add_argument(
        "--compute-scale",
        type=float,
        default=1.0,
        metavar="K",
        help="each replan takes effect K x its measured compute time later, in sim seconds: a flight computer K x "
        "slower (default 1)",
    )
    mc.set_defaults(func=cmd_montecarlo)


def _add_launch(sub) -> None:
    la = sub.add_parser(
        "launch", help="run the ROS 2 graph on a scenario (default: paper case 2 on the nominal ascent)"
    )
    la.add_argument(
        "--scenario", metavar="FILE|NAME", help="a scenario YAML, or a name in config/scenarios (nofault, case1..case4)"
    )
    la.add_argument(
        "--single-process", action="store_true", help="all nodes in one process, on one executor (see --executor)"
    )
    la.add_argument(
        "--executor",
        choices=["events", "multi-threaded"],
        default="events",
        help="--single-process executor: rclpy's EventsExecutor (default; keeps rtf 20) or MultiThreadedExecutor "
        "(about rtf 4 here)",
    )
    la.add_argument("--real-time-factor", type=_finite, help="override the scenario's sim seconds per wall second")
    la.add_argument(
        "--compute-scale",
        type=_finite,
        default=None,
        metavar="K",
        help="each replan takes effect K x its measured compute time after its state, in sim seconds: a flight "
        "computer K x slower (K no less than the real-time factor; default: off, a replan takes effect when it comes)",
    )
    la.add_argument(
        "--lockstep",
        action="store_true",
        help="the simulator flies as fast as the CPU allows but never past a replan in flight (the real-time factor is "
        "unused; K = 1 unless --compute-scale)",
    )
    la.add_argument("--out", default="bags", metavar="DIR", help="where the MCAP and the figure go (default bags/)")
    la.add_argument(
        "--namespace",
        default="",
        metavar="NS",
        help="run the whole graph, recorder included, under /NS (ROS name rules; its clock is /NS/clock), beside other "
        "vehicles on one domain",
    )
    la.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=8765,
        default=None,
        metavar="PORT",
        help="also serve the flight live to Foxglove on ws://127.0.0.1:PORT (default 8765; 0: any free port; needs "
        "foxglove-sdk)",
    )
    la.set_defaults(func=cmd_launch)


def _add_replay(sub) -> None:
    rp = sub.add_parser(
        "replay", help="republish a recording, or --replan to check decisions against the current solver"
    )
    rp.add_argument("file", metavar="FILE")
    rp.add_argument("--replan", action="store_true")
    rp.add_argument(
        "--warm-start",
        default="neighbour",
        choices=["neighbour", "network", "none"],
        help="warm start of the re-solves (default: the replanner's)",
    )
    rp.add_argument("--rate", type=_finite, default=1.0, help="playback speed relative to the recorded sim time")
    rp.set_defaults(func=cmd_replay)


def _add_nominal(sub) -> None:
    n = sub.add_parser("nominal", help="solve and cache the nominal (fault-free) ascent")
    n.add_argument("--out", metavar="FILE", help="where to write it (default: the package's data file)")
    n.set_defaults(func=cmd_nominal)


SUBCOMMANDS = (
    _add_solve,
    _add_compare,
    _add_bench,
    _add_dataset,
    _add_train,
    _add_evaluate,
    _add_montecarlo,
    _add_launch,
    _add_replay,
    _add_nominal,
)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mav-replan", description="Thrust-drop fault replanning for a Mars ascent vehicle (SJTR).")
    p.add_argument("--config", metavar="DIR", help="configuration directory (default: the package's config/)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in SUBCOMMANDS:
        add(sub)
    return p


def check_ranges(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The bounds argparse's types do not check; a violation is a usage error (status 2)."""
    if getattr(args, "repeat", 1) is not None and getattr(args, "repeat", 1) < 1:
        parser.error("--repeat must be at least 1")
    if getattr(args, "max_iterations", None) is not None and args.max_iterations < 1:
        parser.error("--max-iterations must be at least 1")
    if getattr(args, "time_budget", None) is not None and args.time_budget <= 0:
        parser.error("--time-budget must be positive")
