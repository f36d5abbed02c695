"""R9 at scale (a benchmark, not a test): false alarms over many nominal flights, and detection
latency and eta error over a grid of injected faults, with the graph's detector settings.

    .venv/bin/python benchmarks/detection_study.py --flights 200 --seed 1 [--out FILE.json]

Nominal flights: seed k, drag scale ~ U[0.8, 1.2], IMU noise 0.05 m/s^2 per axis (2.5x the
graph's default), 10 Hz, detector threshold 0.9, persistence 4 (the detector node's defaults).
Each flight runs to stage-1 burn-out (the study is of stage-1 detection; the detector also
watches the orbit burn). The grid flies each (t_fail, eta) once with the same noise, drag 1.0,
and stops at the first detection. Prints a summary and writes everything to JSON; resumable it is
not (a few minutes on one core).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.detection import DetectorParams
from mav_replan_ros.runtime.threads import pin_threads

GRAPH_DETECTOR = DetectorParams(threshold=0.9, persistence=4, min_time_s=0.5)
T_GRID = [2.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
ETA_GRID = [0.15, 0.25, 0.35, 0.5, 0.7]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", type=float, default=0.05, help="IMU noise, m/s^2 per axis (1 sigma)")
    ap.add_argument("--out", default="benchmarks/results/detection_study.json")
    a = ap.parse_args(argv)
    if a.flights < 0:
        ap.error("--flights must be >= 0")
    pin_threads()
    from tqdm import tqdm

    cfg = load_config()
    rng = np.random.default_rng(a.seed)
    t0 = time.perf_counter()
    nominal = []
    for k in tqdm(range(a.flights), desc="nominal flights", unit="flight"):
        drag = float(rng.uniform(0.8, 1.2))
        r = run_scenario(
            cfg,
            Scenario(
                t_fail=None,
                imu_rate_hz=10.0,
                imu_noise=a.noise,
                drag_scale=drag,
                seed=a.seed * 100_000 + k,
                detector=GRAPH_DETECTOR,
                detection_only=True,
            ),
        )
        nominal.append(
            {
                "seed": a.seed * 100_000 + k,
                "drag_scale": drag,
                "false_alarm": r.detection is not None,
                "at_s": r.detection.detection_time if r.detection else None,
            }
        )
    grid = []
    cells = [(t, e) for t in T_GRID for e in ETA_GRID]
    for j, (t, e) in enumerate(tqdm(cells, desc="fault grid", unit="fault")):
        r = run_scenario(
            cfg,
            Scenario(
                t_fail=t,
                eta=e,
                imu_rate_hz=10.0,
                imu_noise=a.noise,
                seed=a.seed * 1000 + j,
                detector=GRAPH_DETECTOR,
                detection_only=True,
            ),
        )
        d = r.detection
        grid.append(
            {
                "t_fail_s": t,
                "eta": e,
                "detected": d is not None,
                "latency_s": d.detection_time - t if d else None,
                "onset_error_s": d.fault_time - t if d else None,
                "eta_error": d.eta - e if d else None,
            }
        )
    wall = time.perf_counter() - t0
    fa = sum(n["false_alarm"] for n in nominal)
    det = [g for g in grid if g["detected"]]
    lat = np.array([g["latency_s"] for g in det])
    err = np.abs(np.array([g["eta_error"] for g in det]))
    summary = {
        "flights": a.flights,
        "false_alarms": fa,
        "noise_mps2": a.noise,
        "grid_faults": len(grid),
        "detected": len(det),
        "latency_s_max": float(lat.max()) if len(lat) else None,
        "latency_s_median": float(np.median(lat)) if len(lat) else None,
        "eta_error_abs_max": float(err.max()) if len(err) else None,
        "eta_error_abs_median": float(np.median(err)) if len(err) else None,
        "wall_s": wall,
    }
    print(json.dumps(summary, indent=2))
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "nominal": nominal, "grid": grid}, indent=1))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
