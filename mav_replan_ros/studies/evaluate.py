"""``mav-replan evaluate``: cold vs warm-started SJTR on the same random faults (Dask, resumable),
with the statistics of the paper's Section IV-A and the orbit-type map (its Fig. 4), one panel per
variant, plus agreement with the multi-step baseline on a subset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.model.orbit import ORBIT_TYPE_COLOURS
from ..core.planning.plan import TIMING_SPLIT, latency_summary
from ..core.planning.warmstart import DEFAULT_MODEL, DEFAULT_NEIGHBOURS
from .dataset import MANIFEST, MANIFEST_DEFAULTS, read_dataset, run_sharded
from .workers import evaluate_shard

VARIANTS = ("cold", "network", "neighbour")


def evaluate(
    n,
    seed,
    out,
    variants=VARIANTS,
    model=DEFAULT_MODEL,
    neighbours=DEFAULT_NEIGHBOURS,
    baseline=0,
    workers=2,
    scheduler=None,
    shard_size=25,
    config_dir=None,
    progress=True,
    state_dispersion=(0.0, 0.0, 0.0),
    reference=None,
):
    """``state_dispersion``: 1-sigma errors (m, m/s, kg) added to each fault state (seeded per fault).
    ``reference``: another evaluate run on the same faults (say at N = 100, by ``--config``);
    each variant's orbit types are then compared with its cold start's too."""
    sd = [float(x) for x in state_dispersion]
    ref = reference_types(reference, n, seed, sd) if reference is not None else None  # refused before any solve
    kwargs = {
        "variants": list(variants),
        "model": str(model),
        "neighbours": str(neighbours),
        "baseline_upto": int(baseline),
        "state_dispersion": sd,
    }
    stats = run_sharded(
        evaluate_shard,
        kwargs,
        n,
        seed,
        out,
        workers,
        scheduler,
        shard_size,
        config_dir,
        progress,
        "evaluate",
        manifest_extra={
            "variants": list(variants),
            "baseline": int(baseline),
            "model": Path(model).name,
            "neighbours": Path(neighbours).name,
            "state_dispersion": sd,
        },
    )
    return stats, summarise(out, variants, ref)


def reference_types(reference, n: int, seed: int, state_dispersion: list[float]) -> dict[int, str]:
    """{fault index: orbit type} of the cold start in another evaluate run of the same faults
    (n, seed and state dispersion: :func:`.sampling.sample_faults` draws other faults for another
    n); a one-line InputError if it is none."""
    d = Path(reference)
    if not (d / MANIFEST).is_file():
        raise InputError(f"--reference {d}: no evaluate run there (no {MANIFEST})")
    have = MANIFEST_DEFAULTS | json.loads((d / MANIFEST).read_text())
    if (have.get("n"), have.get("seed"), have.get("state_dispersion")) != (n, seed, state_dispersion):
        raise InputError(
            f"--reference {d} holds other faults (n {have.get('n')}, seed {have.get('seed')}, state dispersion "
            f"{have.get('state_dispersion')}; here n {n}, seed {seed}, {state_dispersion})"
        )
    t = read_dataset(d).to_pydict()
    cold = [(i, k) for i, k, v in zip(t.get("index", []), t.get("orbit_type", []), t.get("variant", [])) if v == "cold"]
    if not cold:
        raise InputError(f"--reference {d} holds no cold-start results (run it with --variants cold)")
    return dict(cold)


def summarise(out, variants=VARIANTS, reference: dict[int, str] | None = None) -> dict:
    t = read_dataset(out).to_pydict()
    res = {}
    var = np.array(t["variant"])
    for v in variants:
        m = var == v
        if not m.any():
            continue
        rt = np.array(t["runtime_s"])[m] * 1e3
        it = np.array(t["iterations"])[m]
        types = np.array(t["orbit_type"])[m]
        gen = np.array(t["general_type"])[m]
        has_gen = gen != ""
        res[v] = {
            "faults": int(m.sum()),
            "mean_ms": float(rt.mean()),
            "median_ms": float(np.median(rt)),
            "p99_ms": float(np.percentile(rt, 99)),
            "mean_iterations": float(it.mean()),
            "median_iterations": float(np.median(it)),
            "converged": float(np.mean(np.array(t["converged"])[m])),
            "verified": float(np.mean(np.array(t["verified"])[m])),
            "warm_used": float(np.mean(np.array(t["warm_used"])[m])),
            "types": {k: int(np.sum(types == k)) for k in "ABCD"},
            "baseline_faults": int(has_gen.sum()),
            "baseline_agreement": float(np.mean(types[has_gen] == gen[has_gen])) if has_gen.any() else None,
        }
        if "latency_s" in t:  # records written before the latency was recorded have none
            res[v] |= latency_summary(np.array(t["latency_s"])[m], {k: np.array(t[k])[m] for k in TIMING_SPLIT})
        res[v]["cold_agreement"] = _agreement(t, var, v, "cold")
        if reference is not None:
            pairs = [
                (reference[i], k) for i, k in zip(np.array(t["index"])[m].tolist(), types.tolist()) if i in reference
            ]
            res[v]["reference_faults"] = len(pairs)
            res[v]["reference_agreement"] = float(np.mean([a == b for a, b in pairs])) if pairs else None
    return res


def _agreement(t: dict, var: np.ndarray, v: str, ref: str) -> float | None:
    """The share of the faults both variants attempted (converged or not) on which ``v`` gives
    ``ref``'s orbit type (None for ``ref`` itself, or without common faults)."""
    if v == ref:
        return None
    idx, types = np.array(t["index"]), np.array(t["orbit_type"])
    want = dict(zip(idx[var == ref].tolist(), types[var == ref].tolist()))
    got = [(want[i], k) for i, k in zip(idx[var == v].tolist(), types[var == v].tolist()) if i in want]
    return float(np.mean([a == b for a, b in got])) if got else None


def render(summary: dict) -> str:
    hdr = (
        f"{'variant':>9} {'faults':>6} {'mean ms':>8} {'median ms':>9} {'p99 ms':>8} {'mean it':>7} {'median it':>9} "
        f"{'conv':>6} {'verif':>6} {'warm used':>9} {'A/B/C/D':>16} {'agree w/ baseline':>18}"
    )
    rows, split = [hdr], []
    for v, s in summary.items():
        ab = "/".join(str(s["types"][k]) for k in "ABCD")
        agree = (
            f"{100 * s['baseline_agreement']:.1f}% of {s['baseline_faults']}"
            if s["baseline_agreement"] is not None
            else "-"
        )
        rows.append(
            f"{v:>9} {s['faults']:>6} {s['mean_ms']:>8.1f} {s['median_ms']:>9.1f} {s['p99_ms']:>8.1f} "
            f"{s['mean_iterations']:>7.2f} {s['median_iterations']:>9.1f} {100 * s['converged']:>5.1f}% "
            f"{100 * s['verified']:>5.1f}% {100 * s['warm_used']:>8.1f}% {ab:>16} {agree:>18}"
        )
        parts = []
        if "latency_p50_s" in s:  # records written before the latency was recorded have none
            parts.append(
                f"latency (request to verified plan): p50 {1e3 * s['latency_p50_s']:.1f} ms, p99 "
                f"{1e3 * s['latency_p99_s']:.1f} ms; median split: "
                + ", ".join(f"{k[:-2]} {1e3 * s['median_' + k]:.1f}" for k in TIMING_SPLIT)
                + " ms"
            )
        if s.get("cold_agreement") is not None:
            parts.append(f"orbit types equal the cold start's on {100 * s['cold_agreement']:.1f}%")
        if s.get("reference_agreement") is not None:
            parts.append(
                f"the reference cold start's on {100 * s['reference_agreement']:.1f}% of {s['reference_faults']}"
            )
        if parts:
            split.append(f"{v:>9} " + "; ".join(parts))
    return "\n".join(rows + split)


def orbit_type_map(out, path, variants=VARIANTS) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = read_dataset(out).to_pydict()
    var = np.array(t["variant"])
    present = [v for v in variants if np.any(var == v)]
    fig, axes = plt.subplots(
        1, len(present), figsize=(4.2 * len(present), 3.8), squeeze=False, sharey=True, constrained_layout=True
    )
    for ax, v in zip(axes[0], present):
        m = var == v
        tf, eta, ty = np.array(t["t_fail_s"])[m], np.array(t["eta"])[m], np.array(t["orbit_type"])[m]
        ok = np.array(t["converged"])[m] & np.array(t["verified"])[m]
        for k, col in ORBIT_TYPE_COLOURS.items():
            sel = (ty == k) & ok
            ax.scatter(tf[sel], 100 * eta[sel], s=6, color=col, label=f"{k} ({sel.sum()})", linewidths=0)
        bad = ~ok
        if bad.any():
            ax.scatter(
                tf[bad], 100 * eta[bad], s=14, marker="x", c="k", label=f"not verified ({bad.sum()})", linewidths=0.8
            )
        ax.set_title(f"{v} start")
        ax.set_xlabel("fault time t_fail [s]")
        ax.legend(loc="upper right", fontsize=7, markerscale=2)
    axes[0][0].set_ylabel("remaining thrust eta [%]")
    fig.suptitle("Orbit type over the fault space (A original, B rescue I, C rescue II, D failure)")
    fig.savefig(path, dpi=120)
    plt.close(fig)
