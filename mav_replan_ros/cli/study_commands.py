"""``dataset``, ``train``, ``evaluate`` and ``montecarlo``: the offline studies over random faults (Dask, torch)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..core.errors import InputError
from .report import dataset_line, montecarlo_table, training_lines


def cmd_dataset(args) -> int:
    from ..studies.dataset import generate

    stats = generate(
        args.n,
        args.seed,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        shard_size=args.shard_size,
        config_dir=args.config,
        state_dispersion=_state_dispersion(args.state_dispersion),
    )
    print(dataset_line(args.out, stats, args.workers))
    return 0


def cmd_train(args) -> int:
    from ..studies.training import train

    rep = train(
        args.data,
        args.out,
        neighbours_out=args.neighbours_out,
        figure=args.figure,
        epochs=args.epochs,
        seed=args.seed,
        config_dir=args.config,
    )
    print(training_lines(rep, args.out, args.neighbours_out, args.figure))
    return 0


def _variants(text: str) -> tuple[str, ...]:
    from ..studies.evaluate import VARIANTS

    variants = tuple(v.strip() for v in text.split(",") if v.strip())
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise InputError(f"unknown variant(s) {', '.join(bad) or '(none)'}; choose from {', '.join(VARIANTS)}")
    return variants


def _state_dispersion(text: str) -> tuple[float, float, float]:
    """``SIGMA_R_M,SIGMA_V_MPS,SIGMA_M_KG``: three finite numbers >= 0, or a one-line InputError."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise InputError(
            f"--state-dispersion is SIGMA_R_M,SIGMA_V_MPS,SIGMA_M_KG, three numbers >= 0 (e.g. 300,3,0.5), got {text!r}"
        )
    return values[0], values[1], values[2]


def cmd_evaluate(args) -> int:
    from ..core.planning.warmstart import DEFAULT_MODEL, DEFAULT_NEIGHBOURS
    from ..studies.evaluate import evaluate, orbit_type_map, render

    variants = _variants(args.variants)
    if args.baseline < 0:
        raise InputError("--baseline must be >= 0")
    stats, summary = evaluate(
        args.n,
        args.seed,
        args.out,
        variants=variants,
        model=args.model or DEFAULT_MODEL,
        neighbours=args.neighbours or DEFAULT_NEIGHBOURS,
        baseline=args.baseline,
        workers=args.workers,
        scheduler=args.scheduler,
        shard_size=args.shard_size,
        config_dir=args.config,
        state_dispersion=_state_dispersion(args.state_dispersion),
        reference=args.reference,
    )
    print(render(summary))
    fig = Path(args.out) / "orbit_type_map.png"
    orbit_type_map(args.out, fig, variants)
    (Path(args.out) / "summary.json").write_text(json.dumps(summary, indent=1))
    print(
        f"{stats['solved']} new faults in {stats['wall_s']:.1f} s; map: {fig}; summary: "
        f"{Path(args.out) / 'summary.json'}"
    )
    return 0


def cmd_montecarlo(args) -> int:
    from ..studies.montecarlo import montecarlo
    from ..studies.montecarlo_figures import write_figures

    summary, flights = montecarlo(
        args.n,
        args.seed,
        args.out,
        faults=args.faults,
        guidance=args.guidance,
        dispersions=args.dispersions,
        workers=args.workers,
        scheduler=args.scheduler,
        shard_size=args.shard_size,
        config_dir=args.config,
        ceiling=args.ceiling,
        compute_scale=args.compute_scale,
    )
    summary["figures"] = [str(p) for p in write_figures(args.out, summary, flights, args.config)]
    (Path(summary["run"]["dir"]) / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({"summary": summary, "flights": flights}) if args.json else montecarlo_table(summary))
    return 0
