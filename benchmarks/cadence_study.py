"""The guidance cycle's cadence (a benchmark, not a test): insertion errors against the replan
cadence, on dispersed flights, with the open loop for comparison; and what the study rates of
the simulator (IMU rate, sim step) cost against the graph's.

    .venv/bin/python benchmarks/cadence_study.py [--seeds 4] [--cadences 5 10 20 40 80]
        [--flights none case2] [--out FIGURE.png] [--json FILE.json]
    .venv/bin/python benchmarks/cadence_study.py --rates [--seeds 3]

Each flight: dispersions drawn from seed k (``draw_dispersion``, config/dispersions.yaml), the
ROS-free closed loop with measured latency, IMU 10 Hz, sim step 0.1 s in the burns and 1 s in
the coast; "none" flies without a fault, "case2" with the paper's case-2 step (36.78 s, eta
0.2412). The errors are the truth's orbit after cut-off against the target: |dh| (km), e and the
plane offset max(|di|, |dRAAN|) (deg). ``--rates`` flies the same seeds open loop with a fixed
latency (so only the rates differ) at the graph's rates (50 Hz, 0.02 s steps), the study rates
and coarser ones (5 Hz, 0.2 s, 5 s in the coast), for the orbit, detection and wall time. Results go to JSON
(benchmarks/results/ by default).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.config.params import Config, load_config
from mav_replan_ros.core.flight.closed_loop import Scenario, ScenarioResult, run_scenario
from mav_replan_ros.core.flight.dispersions import draw_dispersion
from mav_replan_ros.core.flight.faults import FaultProfile
from mav_replan_ros.core.flight.replanner import Replanner
from mav_replan_ros.core.model.orbit import orbit_state, reached
from mav_replan_ros.runtime.threads import pin_threads

FLIGHTS = {"none": None, "case2": FaultProfile(kind="step", stage=1, t_fail_s=36.78, eta=0.2412)}
STUDY_RATES = {"imu_rate_hz": 10.0, "dt": 0.1, "coast_dt": 1.0}
GRAPH_RATES = {"imu_rate_hz": 50.0, "dt": 0.02, "coast_dt": 0.02}
RATES = {"graph": GRAPH_RATES, "study": STUDY_RATES, "coarse": {"imu_rate_hz": 5.0, "dt": 0.2, "coast_dt": 5.0}}


def errors(cfg: Config, res: ScenarioResult) -> dict:
    """Insertion errors of a flown scenario and whether it reached its decided orbit."""
    r, v, m = res.final_state
    o = orbit_state(cfg, r, v)
    kind = res.decisions[-1]["orbit_type"] if res.decisions else "A"  # the open loop decides nothing without a fault
    return {
        "orbit_type": kind,
        "reached": bool(reached(cfg, kind, o)),
        "dh_km": abs(o.delta_h) / 1e3,
        "ecc": o.eccentricity,
        "plane_deg": math.degrees(max(abs(o.delta_i), abs(o.delta_raan))),
        "m_kg": float(m),
        "replans": res.replans,
        "failed": res.failed_replans,
        "latency_ms_max": 1e3 * max(res.latencies_s, default=0.0),
        "detected_s": res.detection.detection_time if res.detection else None,
    }


def fly(
    cfg: Config,
    rp: Replanner,
    seed: int,
    flight: str,
    guidance: str,
    cadence: float | None,
    rates: dict,
    lead_s: float | None = None,
) -> dict:
    disp = draw_dispersion(cfg, np.random.default_rng(seed))
    sc = Scenario(
        fault=FLIGHTS[flight], dispersion=disp, guidance=guidance, cadence_s=cadence, seed=seed, lead_s=lead_s, **rates
    )
    t0 = time.perf_counter()
    res = run_scenario(cfg, sc, rp)
    return {
        "seed": seed,
        "flight": flight,
        "guidance": guidance,
        "cadence_s": cadence,
        "wall_s": time.perf_counter() - t0,
    } | errors(cfg, res)


def cadence_rows(cfg: Config, a) -> list[dict]:
    from tqdm import tqdm

    rp = Replanner(cfg)
    jobs = [(s, f, "closed", c) for f in a.flights for c in a.cadences for s in range(1, a.seeds + 1)]
    jobs += [(s, f, "open", None) for f in a.flights for s in range(1, a.seeds + 1)]
    return [fly(cfg, rp, s, f, g, c, STUDY_RATES) for s, f, g, c in tqdm(jobs, desc="flights", unit="flight")]


def rate_rows(cfg: Config, a) -> list[dict]:
    """Open-loop flights (the simulator's and the detector's part alone) at each set of rates."""
    rp = Replanner(cfg)
    rows = []
    for s in range(1, a.seeds + 1):
        for f in a.flights:
            for name, rates in RATES.items():
                rows.append({"rates": name} | fly(cfg, rp, s, f, "open", None, rates, lead_s=0.5))
    return rows


def figure(rows: list[dict], cadences: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = (("dh_km", "|dh| [km]"), ("ecc", "eccentricity"), ("plane_deg", "plane offset [deg]"))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    xs = list(range(len(cadences))) + [len(cadences)]
    labels = [f"{c:g}" for c in cadences] + ["open"]
    for flight, marker in (("none", "o"), ("case2", "s")):
        sel = [r for r in rows if r["flight"] == flight]
        if not sel:
            continue
        groups = [[r for r in sel if r["guidance"] == "closed" and r["cadence_s"] == c] for c in cadences] + [
            [r for r in sel if r["guidance"] == "open"]
        ]
        for ax, (k, title) in zip(axes, keys):
            for x, g in zip(xs, groups):
                vals = np.maximum([r[k] for r in g], 1e-9)
                ax.scatter(
                    np.full(len(vals), x + (0.1 if flight == "case2" else -0.1)),
                    vals,
                    marker=marker,
                    s=18,
                    alpha=0.6,
                    color="C0" if flight == "none" else "C1",
                    label=f"{flight}" if x == 0 else None,
                )
            ax.plot(
                [x + (0.1 if flight == "case2" else -0.1) for x in xs],
                [np.median([r[k] for r in g]) if g else np.nan for g in groups],
                color="C0" if flight == "none" else "C1",
                lw=1,
            )
    for ax, (k, title) in zip(axes, keys):
        ax.set_yscale("log")
        ax.set_xticks(xs, labels)
        ax.set_xlabel("cadence [s] (burns)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].axhline(1.0, color="k", ls=":", lw=0.8)
    axes[1].axhline(1e-3, color="k", ls=":", lw=0.8)
    axes[2].axhline(0.05, color="k", ls=":", lw=0.8)
    axes[0].legend(title="fault")
    fig.suptitle("Insertion errors against the replan cadence (dispersed flights; dotted: the 'reached' tolerances)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def summary(rows: list[dict], by: tuple[str, ...]) -> list[dict]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in by), []).append(r)
    return [
        dict(zip(by, key))
        | {
            "n": len(g),
            "reached": sum(r["reached"] for r in g),
            "types": "".join(r["orbit_type"] for r in g),
            "dh_km_max": max(r["dh_km"] for r in g),
            "ecc_max": max(r["ecc"] for r in g),
            "plane_deg_max": max(r["plane_deg"] for r in g),
            "replans_mean": float(np.mean([r["replans"] for r in g])),
            "wall_s_mean": float(np.mean([r["wall_s"] for r in g])),
        }
        for key, g in out.items()
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--cadences", type=float, nargs="+", default=[5.0, 10.0, 20.0, 40.0, 80.0])
    ap.add_argument("--flights", nargs="+", choices=sorted(FLIGHTS), default=["none", "case2"])
    ap.add_argument("--rates", action="store_true", help="compare the study rates with the graph's instead")
    ap.add_argument("--out", default="benchmarks/results/cadence_study.png", help="the figure")
    ap.add_argument(
        "--json", default=None, help="results (default benchmarks/results/cadence_study.json, or rate_study.json)"
    )
    a = ap.parse_args(argv)
    pin_threads()
    cfg = load_config()
    t0 = time.perf_counter()
    rows = rate_rows(cfg, a) if a.rates else cadence_rows(cfg, a)
    table = summary(rows, ("rates", "flight") if a.rates else ("flight", "guidance", "cadence_s"))
    for t in table:
        print(json.dumps(t))
    if not a.rates:
        figure(rows, a.cadences, Path(a.out))
        print(f"figure {a.out}")
    out = Path(a.json or f"benchmarks/results/{'rate' if a.rates else 'cadence'}_study.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"wall_s": time.perf_counter() - t0, "summary": table, "flights": rows}, indent=1))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
