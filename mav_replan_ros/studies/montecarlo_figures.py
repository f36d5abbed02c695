"""The Monte Carlo's figures: insertion errors per orbit type (closed against open loop) and the
orbit-type map of a run (the paper's Fig. 4 over the flown faults)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from ..core.config.params import load_config
from ..core.model.orbit import ORBIT_TYPE_COLOURS
from .montecarlo import case_name, comparison_runs, run_name

KIND_MARKERS = {"step": "o", "progressive": "^", "double": "s"}
GUIDANCE_COLOURS = {"closed": "tab:blue", "open": "tab:red"}
ERROR_FLOOR = 1e-7  # exact zeros on the log axes


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def insertion_errors(f: dict, orbit_type: str) -> tuple[float, float, float]:
    """(altitude measure km, eccentricity, plane error deg) of a flight's final state: the altitude
    measure is |dh| for A and B, the perigee altitude for C (whose rule it is)."""
    fin = f["final"]
    alt = fin["perigee_altitude_km"] if orbit_type == "C" else abs(fin["delta_h_km"])
    return alt, fin["eccentricity"], max(abs(fin["delta_i_deg"]), abs(fin["delta_raan_deg"]))


def insertion_error_figure(runs: dict[str, list[dict]], limits: dict[str, tuple], path, title: str) -> None:
    """Cumulative distributions of the insertion errors, one row per decided type A-C, one column
    per error, one line per guidance in ``runs``; ``limits[type]`` = the "reached" bounds
    (altitude, eccentricity, plane; None where the type has none), drawn as dashed lines."""
    plt = _pyplot()
    from matplotlib.ticker import NullFormatter

    types = [t for t in "ABC" if any(f["orbit_type"] == t for fl in runs.values() for f in fl)]
    fig, axes = plt.subplots(
        max(len(types), 1), 3, figsize=(12, 2.8 * max(len(types), 1)), squeeze=False, constrained_layout=True
    )
    for row, t in zip(axes, types):
        labels = (
            "perigee altitude [km] (axis from 150 km below the floor)" if t == "C" else "|dh| [km]",
            "eccentricity",
            "plane error max(|di|, |dRAAN|) [deg]",
        )
        for j, ax in enumerate(row):
            for g, flights in runs.items():
                x = np.sort([insertion_errors(f, t)[j] for f in flights if f["orbit_type"] == t])
                if x.size:
                    x = (
                        np.concatenate([x[:1], x])
                        if (t == "C" and j == 0)
                        else np.maximum(np.concatenate([x[:1], x]), ERROR_FLOOR)
                    )
                    ax.step(
                        x,
                        100 * np.arange(x.size) / (x.size - 1),
                        where="post",
                        color=GUIDANCE_COLOURS.get(g, "k"),
                        label=f"{g} loop ({x.size - 1})",
                    )
            lim = limits[t][j]
            if lim is not None:
                ax.axvline(lim, color="k", ls="--", lw=0.8, label="reached bound")
            if not (t == "C" and j == 0):
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(
                    NullFormatter()
                )  # a span under a decade labels its minor ticks, which overlap
            elif lim is not None:  # C's perigee: the flights near the floor, not an open loop's suborbital few
                ax.set_xlim(left=max(ax.get_xlim()[0], lim - 150.0))
            ax.set_ylim(0, 102)
            ax.set_xlabel(labels[j])
            ax.set_ylabel(f"type {t}: flights [%]")
            ax.legend(fontsize=7, loc="lower right" if not (t == "C" and j == 0) else "upper left")
    fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def orbit_type_map(flights: list[dict], path, title: str) -> None:
    """Final decision (colour) over (fault time, remaining thrust), one panel per faulted stage,
    the marker the fault profile; a ring marks a flight that did not reach its decided orbit
    (A-C). The no-fault flights are a bar chart of their decisions (dark: reached)."""
    from matplotlib.lines import Line2D

    plt = _pyplot()
    stages = sorted({f["fault"]["stage"] for f in flights if f["fault"] is not None})
    clean = [f for f in flights if f["fault"] is None]
    panels = max(len(stages) + (1 if clean else 0), 1)
    fig, axes = plt.subplots(1, panels, figsize=(4.4 * panels + 1.6, 4.0), squeeze=False, constrained_layout=True)
    for ax, stage in zip(axes[0], stages):
        sel = [f for f in flights if f["fault"] is not None and f["fault"]["stage"] == stage]
        for (t, col), (kind, mk) in itertools.product(ORBIT_TYPE_COLOURS.items(), KIND_MARKERS.items()):
            pts = [
                (f["fault"]["t_fail_s"], 100 * f["fault"]["eta"])
                for f in sel
                if f["orbit_type"] == t and f["fault"]["profile"] == kind
            ]
            if pts:
                ax.scatter(*zip(*pts), s=10, color=col, marker=mk, linewidths=0)
        missed = [
            (f["fault"]["t_fail_s"], 100 * f["fault"]["eta"])
            for f in sel
            if not f["reached"] and f["orbit_type"] != "D"
        ]
        if missed:
            ax.scatter(*zip(*missed), s=45, facecolors="none", edgecolors="k", marker="o", linewidths=0.8)
        ax.set_title(f"stage-{stage} faults: {len(sel)} flights, {len(missed)} not reached")
        ax.set_xlabel("fault time t_fail [s]")
        ax.set_ylabel("remaining thrust eta (first drop) [%]")
    if clean:
        ax = axes[0][len(stages)]
        n = [sum(f["orbit_type"] == t for f in clean) for t in ORBIT_TYPE_COLOURS]
        k = [sum(f["orbit_type"] == t and f["reached"] for f in clean) for t in ORBIT_TYPE_COLOURS]
        ax.bar(list(ORBIT_TYPE_COLOURS), n, color=list(ORBIT_TYPE_COLOURS.values()), alpha=0.35)
        ax.bar(list(ORBIT_TYPE_COLOURS), k, color=list(ORBIT_TYPE_COLOURS.values()))
        ax.set_title(f"no fault: {len(clean)} flights, {sum(k)} reached")
        ax.set_ylabel("flights (pale: decided, dark: reached)")
    counts = {t: sum(f["orbit_type"] == t for f in flights) for t in ORBIT_TYPE_COLOURS}
    handles = [
        Line2D([], [], ls="", marker="o", color=c, label=f"{t} ({counts[t]})") for t, c in ORBIT_TYPE_COLOURS.items()
    ]
    handles += [Line2D([], [], ls="", marker=m, color="grey", label=k) for k, m in KIND_MARKERS.items()]
    handles.append(
        Line2D(
            [], [], ls="", marker="o", markersize=8, markerfacecolor="none", markeredgecolor="k", label="not reached"
        )
    )
    fig.legend(handles=handles, loc="outside right center", fontsize=8)
    fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def reached_limits(cfg) -> dict[str, tuple]:
    """The "reached" bounds (mission.yaml ``reached``) in the figure's units, per decided type."""
    r = cfg.mission.reached
    dh_km, e, plane_deg = r.altitude_tol / 1e3, r.eccentricity_tol, math.degrees(r.plane_tol)
    return {"A": (dh_km, e, plane_deg), "B": (dh_km, e, None), "C": (r.perigee_min / 1e3, e, None)}


def write_figures(out, summary: dict, flights: list[dict], config_dir=None) -> list[Path]:
    """The insertion errors (this run against the other guidance's run in OUT, if there is one)
    and this run's orbit-type map, as PNGs in OUT, named by the case and its compute scale (K = 1
    unnamed); returns their paths."""
    run = summary["run"]
    cfg = load_config(config_dir)
    k = float(run.get("compute_scale", 1.0))  # runs of one OUT at several K keep their own figures
    name = run_name(run["guidance"], run["faults"], run["dispersions"], k)
    case = case_name(run["faults"], run["dispersions"]) + ("" if k == 1.0 else f"-k{k:g}")
    runs = comparison_runs(out, run, flights)
    errors, tmap = Path(out) / f"insertion_errors-{case}.png", Path(out) / f"orbit_type_map-{name}.png"
    insertion_error_figure(
        runs,
        reached_limits(cfg),
        errors,
        f"Insertion errors per decided orbit type, {' vs '.join(f'{g} loop' for g in runs)} ({case}, seed "
        f"{run['seed']})",
    )
    orbit_type_map(
        flights,
        tmap,
        f"Final decision per flight, {run['guidance']} loop ({case}, seed {run['seed']}, {len(flights)} flights)",
    )
    return [errors, tmap]
