"""``mav-replan montecarlo``: dispersed flights with random faults, flown closed or open loop on Dask.

Flight i of seed S draws from ``SeedSequence([S, i])`` three independent streams: the dispersion,
the fault and the flight's own noise (IMU, navigation error). So flight i is the same flight
whatever N, closed or open loop, with or without faults (the dispersion does not depend on the
fault stream) - the comparisons are on the same seeds.

A run lives in OUT/<guidance>-<faults>-<dispersions>/ as resumable Parquet shards (see
:func:`.dataset.run_sharded`); a row holds the flight's index, its wall time and its record as JSON
(the flight record's keys: fault, dispersion, decisions, orbit_type, replans, failed_replans, latency_ms,
final, reached; and index, and failures: each failed replan's time and reason). Runs of the other
guidance with the same faults and dispersions in
the same OUT are the comparison of the insertion-error figure. With ``--ceiling`` each record
also holds its ceiling (:mod:`.ceiling`: ceiling_type, ceiling_margin_kg, ceiling_start,
ceiling_s), computed in the worker; the manifest records the flag, so a run folder holds records
of one kind.
"""

from __future__ import annotations

import hashlib
import json
import math
import resource
import time
from pathlib import Path

import numpy as np

from ..core.config.params import Config, DispersionSettings, default_config_dir, load_config
from ..core.errors import InputError
from ..core.flight.closed_loop import Scenario, run_scenario
from ..core.flight.dispersions import Dispersion, dispersion_settings, draw_dispersion
from ..core.flight.faults import random_fault
from ..core.flight.replanner import Replanner
from ..core.model.orbit import ORBIT_TYPES, orbit_state, reached
from ..core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from ..runtime.threads import pin_threads
from .ceiling import ceiling_summary, context_for, with_ceiling
from .dataset import MANIFEST, read_dataset, run_sharded

FAULTS = ("random", "none")
MAX_COMPUTE_SCALE = 1000.0  # a flight computer 1000 x slower than this one is out of any study's scope
GUIDANCE = ("closed", "open")
NOMINAL_TYPE = "A"
"""The orbit type in force before any decision is published: the nominal plan's, the target orbit."""
FINAL_ORBIT_KEYS = (
    "altitude_km",
    "perigee_altitude_km",
    "eccentricity",
    "inclination_deg",
    "raan_deg",
    "delta_h_km",
    "delta_i_deg",
    "delta_raan_deg",
)


def case_name(faults: str, dispersions: str) -> str:
    """What the flights are, whatever the guidance: e.g. ``random-default``; a dispersion file by its stem."""
    label = dispersions if dispersions in ("default", "none") else f"file-{Path(dispersions).stem}"
    return f"{faults}-{label}"


def run_name(guidance: str, faults: str, dispersions: str, compute_scale: float = 1.0) -> str:
    """The run's folder under OUT: e.g. ``closed-random-default``, ``closed-random-default-k30``
    with a compute scale of 30."""
    return f"{guidance}-{case_name(faults, dispersions)}" + ("" if compute_scale == 1.0 else f"-k{compute_scale:g}")


def flight_draws(cfg: Config, seeds, faults: str, settings: DispersionSettings | None):
    """(dispersion, fault profile or None, noise seed) of one flight from its ``[seed, index]``;
    ``settings`` None: no dispersions."""
    d, f, s = np.random.SeedSequence([int(x) for x in seeds]).spawn(3)
    disp = Dispersion.none() if settings is None else draw_dispersion(cfg, np.random.default_rng(d), settings)
    fault = random_fault(cfg, np.random.default_rng(f)) if faults == "random" else None
    return disp, fault, int(s.generate_state(1)[0])


def fly_shard(
    config_dir,
    indices,
    seeds,
    faults: str,
    guidance: str,
    dispersions: str,
    ceiling: bool = False,
    compute_scale: float = 1.0,
) -> list[dict]:
    """Worker task: fly each flight of a shard (truth simulator, detector, guidance) and keep its
    record. One replanner per shard, with the onboard warm start (the node's); IMU and simulator
    at the IMU rate (dispersions.IMU_RATE_HZ); each replan takes effect ``compute_scale`` x its measured compute time
    later (a flight computer that much slower). ``ceiling``: each record also gets its ceiling
    (:mod:`.ceiling`; its time is not in the row's ``wall_s``)."""
    pin_threads()
    cfg = load_config(config_dir)
    settings = dispersion_settings(cfg, dispersions)
    replanner = Replanner(cfg, warm_start=make_warm_start(ONBOARD_WARM_START))
    ctx = context_for(config_dir, replanner.warm_start) if ceiling else None
    rows = []
    for i, s in zip(indices, seeds):
        t0 = time.perf_counter()
        disp, fault, noise_seed = flight_draws(cfg, s, faults, settings)
        sc = Scenario(fault=fault, dispersion=disp, guidance=guidance, seed=noise_seed, compute_scale=compute_scale)
        res = run_scenario(cfg, sc, replanner)
        rec = flight_record(cfg, int(i), res) | {"peak_rss_mb": peak_rss_mb()}
        wall_s = time.perf_counter() - t0
        if ctx is not None:
            rec = with_ceiling(ctx, rec)
        rows.append({"index": int(i), "wall_s": wall_s, "flight": json.dumps(rec, allow_nan=False)})
    return rows


def flight_record(cfg: Config, index: int, res) -> dict:
    """A flown scenario (``ScenarioResult``) as its flight record."""
    r, v, m = res.final_state
    orbit = orbit_state(cfg, np.asarray(r, float), np.asarray(v, float))
    od = orbit.as_dict()
    decisions = [
        {"t_s": float(d["t_s"]), "orbit_type": str(d["orbit_type"]), "reason": str(d["reason"])} for d in res.decisions
    ]
    orbit_type = str(decisions[-1]["orbit_type"]) if decisions else NOMINAL_TYPE
    lat_ms = 1e3 * np.asarray(res.latencies_s, float)
    return {
        "index": index,
        "fault": None if res.fault is None else res.fault.as_dict(),  # {t_fail_s, eta, profile (the kind), stage, ...}
        "dispersion": res.dispersion.as_dict(),
        "decisions": decisions,
        "orbit_type": orbit_type,
        "replans": int(res.replans),
        "failed_replans": int(res.failed_replans),
        # each failed replan's (t [s], reason): what a failure count alone cannot tell
        "failures": [[float(t), str(why)] for t, why in getattr(res, "counters", {}).get("failures", [])],
        "latency_ms": {"p50": float(np.median(lat_ms)), "max": float(lat_ms.max())}
        if lat_ms.size
        else {"p50": None, "max": None},
        "final": {"r_m": [float(x) for x in r], "v_mps": [float(x) for x in v], "m_kg": float(m)}
        | {k: float(od[k]) for k in FINAL_ORBIT_KEYS},
        "reached": bool(reached(cfg, orbit_type, orbit)),
        "truth_at_detection": res.truth_at_detection,  # the true state at the first declaration (None without one)
        "switch_deg": [
            float(x) for x in res.counters.get("switch_deg", [])
        ],  # the thrust direction's step at each flown plan's start
        "compute_s": float(np.sum(res.latencies_s)),  # the replans' compute time in the flight
        "latencies_ms": [round(float(x), 2) for x in lat_ms],  # each replan's compute time
        "late": int(res.counters.get("late", 0)),  # flown plans whose answer came after their start
        "stretched": int(res.counters.get("stretched", 0)),  # plans in force stretched to a new fault estimate
    }


def peak_rss_mb() -> float:
    """The worker process's peak resident memory so far [MB] (Linux reports ru_maxrss in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _file_hash(dispersions: str) -> str | None:
    if dispersions in ("default", "none"):
        return None
    return hashlib.sha256(Path(dispersions).read_bytes()).hexdigest()[:16]


def manifest_extra(faults: str, guidance: str, dispersions: str, ceiling: bool, compute_scale: float = 1.0) -> dict:
    """What a run's manifest holds besides n, seed and the configuration: a rerun with other values
    is refused, so a run folder never mixes records with and without the ceiling, or of two
    compute scales."""
    return {
        "faults": faults,
        "guidance": guidance,
        "run": run_name(guidance, faults, dispersions, compute_scale),
        "dispersions_hash": _file_hash(dispersions),
        "ceiling": bool(ceiling),
    } | ({"compute_scale": float(compute_scale)} if compute_scale != 1.0 else {})


def montecarlo(
    n: int,
    seed: int,
    out,
    faults: str = "random",
    guidance: str = "closed",
    dispersions: str = "default",
    workers: int = 2,
    scheduler: str | None = None,
    shard_size: int = 10,
    config_dir=None,
    progress: bool = True,
    ceiling: bool = False,
    compute_scale: float = 1.0,
) -> tuple[dict, list[dict]]:
    """Fly (or complete) a run; returns its summary and the flight records, in index order.
    ``ceiling``: each flight's ceiling too (:mod:`.ceiling`), and the summary's ``ceiling``;
    ``compute_scale``: each replan takes effect that many times its compute time later."""
    if faults not in FAULTS or guidance not in GUIDANCE:
        raise InputError(f"--faults is one of {', '.join(FAULTS)}, --guidance one of {', '.join(GUIDANCE)}")
    if not (math.isfinite(compute_scale) and 0.0 < compute_scale <= MAX_COMPUTE_SCALE):
        raise InputError(f"--compute-scale must be a number in (0, {MAX_COMPUTE_SCALE:g}], got {compute_scale!r}")
    config_dir = Path(config_dir) if config_dir else default_config_dir()
    if dispersions not in ("default", "none"):
        dispersions = str(Path(dispersions).resolve())
        dispersion_settings(load_config(config_dir), dispersions)  # a bad file is a usage error here, not in a worker
    run_dir = Path(out) / run_name(guidance, faults, dispersions, compute_scale)
    kwargs = (
        {"faults": faults, "guidance": guidance, "dispersions": dispersions}
        | ({"ceiling": True} if ceiling else {})
        | ({"compute_scale": compute_scale} if compute_scale != 1.0 else {})
    )
    stats = run_sharded(
        fly_shard,
        kwargs,
        n,
        seed,
        run_dir,
        workers,
        scheduler,
        shard_size,
        config_dir,
        progress,
        "montecarlo",
        manifest_extra=manifest_extra(faults, guidance, dispersions, ceiling, compute_scale),
        inputs=[[seed, i] for i in range(n)],
        unit="flight",
    )
    rows = read_rows(run_dir)
    flights = [json.loads(r["flight"]) for r in rows]
    run = {
        "n": n,
        "seed": seed,
        "faults": faults,
        "guidance": guidance,
        "dispersions": dispersions,
        "dir": str(run_dir),
        "compute_scale": compute_scale,
    }
    summary = summarise(flights, load_config(config_dir) if ceiling else None, compute_scale) | {
        "run": run | ({"ceiling": True} if ceiling else {}),
        "wall": {
            "wall_s": stats["wall_s"],
            "flights_flown": stats["solved"],
            "workers": workers,
            "flight_s_total": float(sum(r["wall_s"] for r in rows)),
        },
    }
    return summary, flights


def read_rows(run_dir) -> list[dict]:
    """The shard rows of a run, in index order."""
    return sorted(read_dataset(run_dir).to_pylist(), key=lambda r: r["index"])


def comparison_runs(out, run: dict, flights: list[dict]) -> dict[str, list[dict]]:
    """This run's flights and those of the other guidance on the same seed and flights in OUT,
    restricted to the flights both have flown."""
    runs = {run["guidance"]: flights}
    for g in GUIDANCE:
        d = Path(out) / run_name(g, run["faults"], run["dispersions"], run.get("compute_scale", 1.0))
        if (
            g != run["guidance"]
            and (d / MANIFEST).exists()
            and json.loads((d / MANIFEST).read_text())["seed"] == run["seed"]
            and any(d.glob("shard-*.parquet"))
        ):
            runs[g] = [json.loads(r["flight"]) for r in read_rows(d)]
    common = set.intersection(*({f["index"] for f in fl} for fl in runs.values()))
    return {g: [f for f in runs[g] if f["index"] in common] for g in GUIDANCE if g in runs}


def summarise(flights: list[dict], cfg: Config | None = None, compute_scale: float = 1.0) -> dict:
    """Per final decision: flights and how many reached it; A-C together; the no-fault flights'
    reached-A share; replans, failures, late plans and latency (``sim_latency_s``: compute_scale x
    each replan's compute time); the replans' compute per flight and the workers' peak memory; with
    ``cfg``, and flights that carry their ceiling, the ``ceiling`` (:func:`.ceiling.ceiling_summary`)."""

    def share(k: int, m: int) -> float | None:
        return 100.0 * k / m if m else None

    types = {}
    for t in ORBIT_TYPES:
        sel = [f for f in flights if f["orbit_type"] == t]
        k = sum(f["reached"] for f in sel)
        types[t] = {"flights": len(sel), "reached": k, "reached_pct": share(k, len(sel))}
    abc = [f for f in flights if f["orbit_type"] != "D"]
    clean = [f for f in flights if f["fault"] is None]
    clean_a = sum(f["orbit_type"] == "A" and f["reached"] for f in clean)
    p50 = [f["latency_ms"]["p50"] for f in flights if f["latency_ms"]["p50"] is not None]
    mx = [f["latency_ms"]["max"] for f in flights if f["latency_ms"]["max"] is not None]
    return {
        "flights": len(flights),
        "types": types,
        "abc": {
            "flights": len(abc),
            "reached": sum(f["reached"] for f in abc),
            "reached_pct": share(sum(f["reached"] for f in abc), len(abc)),
        },
        "no_fault": {"flights": len(clean), "reached_a": clean_a, "reached_a_pct": share(clean_a, len(clean))},
        "replans": {
            "mean": float(np.mean([f["replans"] for f in flights])) if flights else 0.0,
            "max": max((f["replans"] for f in flights), default=0),
        },
        "failed_replans": {
            "total": sum(f["failed_replans"] for f in flights),
            "flights": sum(f["failed_replans"] > 0 for f in flights),
        },
        "latency_ms": {"p50": float(np.median(p50)) if p50 else None, "max": max(mx, default=None)},
        "switch_deg": _percentiles([x for f in flights for x in f.get("switch_deg", [])]),
        "compute_s_per_flight": _percentiles([f["compute_s"] for f in flights if "compute_s" in f]),
        "late_plans": {
            "total": sum(f.get("late", 0) for f in flights),
            "flights": sum(f.get("late", 0) > 0 for f in flights),
        },
        "stretched_plans": {
            "total": sum(f.get("stretched", 0) for f in flights),
            "flights": sum(f.get("stretched", 0) > 0 for f in flights),
        },
        "sim_latency_s": _percentiles([compute_scale * x / 1e3 for f in flights for x in f.get("latencies_ms", [])]),
        "peak_rss_mb": max((f["peak_rss_mb"] for f in flights if "peak_rss_mb" in f), default=None),
    } | (
        {"ceiling": ceiling_summary(cfg, flights)}
        if cfg is not None and any("ceiling_type" in f for f in flights)
        else {}
    )


def _percentiles(xs: list[float]) -> dict:
    """p50, p99 and max of ``xs`` (None each when empty)."""
    if not xs:
        return {"p50": None, "p99": None, "max": None}
    p50, p99 = np.percentile(xs, [50, 99])
    return {"p50": float(p50), "p99": float(p99), "max": float(np.max(xs))}
