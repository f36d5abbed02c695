"""The guidance cycle against the flight computer's speed (a benchmark, not a test): the summaries
of ``mav-replan montecarlo --compute-scale K`` runs side by side, as a table and a figure.

    mav-replan montecarlo --n 1000 --seed 1 --faults random --ceiling --workers 2 --compute-scale K --out OUT
    .venv/bin/python benchmarks/compute_scale.py SUMMARY.json [SUMMARY.json ...] [--out FIGURE.png] [--markdown FILE.md]

Each summary is the ``<run>_summary.json`` a run writes (K = 1: the run without ``--compute-scale``).
Per K: decided orbit reached (of decided A-C), each flight's ceiling attained, the orbit types,
failed and late replans, the replans' sim latency (K x compute, p50 and p99) and wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

TYPES = ("A", "B", "C", "D")


def row(summary: dict) -> dict:
    """The figures of one run's summary, keyed for the table and the figure."""
    ceiling = summary.get("ceiling") or {}
    return {
        "k": float(summary["run"].get("compute_scale", 1.0)),
        "flights": int(summary["flights"]),
        "types": {t: int(summary["types"][t]["flights"]) for t in TYPES},
        "reached": (int(summary["abc"]["reached"]), int(summary["abc"]["flights"])),
        "ceiling": (int(ceiling["attained"]), int(ceiling["flights"])) if ceiling else None,
        "failed": int(summary["failed_replans"]["total"]),
        "late": int(summary["late_plans"]["total"]),
        "latency_p50": float(summary["sim_latency_s"]["p50"]),
        "latency_p99": float(summary["sim_latency_s"]["p99"]),
        "wall_s": float(summary["wall"]["wall_s"]),
    }


def _pct(pair) -> str:
    return "-" if pair is None else f"{pair[0]}/{pair[1]} = {100.0 * pair[0] / max(pair[1], 1):.1f} %"


def markdown(rows: list[dict]) -> str:
    lines = [
        (
            "| K | A | B | C | D | decided reached | ceiling attained | failed replans | late plans | sim latency p50 "
            "/ p99 [s] | wall [s] |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        t = r["types"]
        lines.append(
            f"| {r['k']:g} | {t['A']} | {t['B']} | {t['C']} | {t['D']} | {_pct(r['reached'])} | {_pct(r['ceiling'])} | "
            f"{r['failed']} | {r['late']} | {r['latency_p50']:.2f} / {r['latency_p99']:.2f} | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines)


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks = [r["k"] for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    share = lambda pair: float("nan") if pair is None else 100.0 * pair[0] / max(pair[1], 1)
    ax[0].plot(ks, [share(r["reached"]) for r in rows], "o-", label="decided orbit reached")
    ax[0].plot(ks, [share(r["ceiling"]) for r in rows], "s-", label="ceiling attained")
    ax[0].set(ylabel="% of flights", title="outcome")
    for t in TYPES:
        ax[1].plot(ks, [r["types"][t] for r in rows], "o-", label=t)
    ax[1].set(ylabel="flights", title="decided orbit type")
    ax[2].plot(ks, [r["latency_p50"] for r in rows], "o-", label="sim latency p50")
    ax[2].plot(ks, [r["latency_p99"] for r in rows], "s-", label="sim latency p99")
    ax[2].set(ylabel="s of flight", yscale="log", title="replan latency")
    for a in ax:
        a.set(xscale="log", xlabel="compute scale K (flight computer K x slower)")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{rows[0]['flights']} faulted flights per K, closed loop")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("summaries", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, help="the figure (PNG)")
    ap.add_argument("--markdown", type=Path, help="also write the table here")
    a = ap.parse_args(argv)
    try:
        rows = sorted((row(json.loads(p.read_text())) for p in a.summaries), key=lambda r: r["k"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"compute_scale: error: not a montecarlo summary: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    table = markdown(rows)
    print(table)
    if a.markdown:
        a.markdown.write_text(table + "\n")
    if a.out:
        figure(rows, a.out)
        print(f"figure: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
