"""The command line's text: a plan's summary, the benchmark table and the one-line reports of
the study and replay commands. Formatting only; the numbers come from the commands."""

from __future__ import annotations

from ..core.model.orbit import ORBIT_TYPE_NAMES


def summary(plan) -> str:
    """A plan as a few readable lines: the decision, the solver, verification, phases, final orbit."""
    d = plan.to_dict()
    f, fin = d["fault"], d["final"]
    title = "general method (downgrade P4 -> P3 -> P2)" if plan.method == "general" else "SJTR replan"
    lines = [
        (
            f"{title}: fault at t = {f['t_fail_s']:.2f} s, eta = {f['eta']:.4f} "
            f"(state at t = {d['initial_state']['t_s']:.2f} s, m = {d['initial_state']['m_kg']:.2f} kg)"
        ),
        f"decision:  {plan.orbit_type} - {ORBIT_TYPE_NAMES[plan.orbit_type]}",
        (
            f"solver:    {plan.status} after {plan.iterations} iterations in {plan.solve_time:.3f} s "
            f"(build {d['timing']['build_s']:.3f} s, conic {d['timing']['conic_s']:.3f} s)"
            + (f"; {plan.message}" if plan.message else "")
        ),
        (
            f"latency:   {plan.latency:.3f} s from the request to the verified plan (verification "
            f"{d['timing'].get('verification_s', 0.0):.3f} s)"
        ),
    ]
    v = d["verification"]
    if v is not None:
        lines.append(
            f"verified:  {'yes' if plan.verified else 'NO'} (re-integration differs by {v['position_error_m']:.1f} m, "
            f"{v['velocity_error_mps']:.3f} m/s{'; ' + v['reason'] if v['reason'] else ''})"
        )
    lines += [
        "phases:    " + ("; ".join(_phase_text(p) for p in d["phases"]) or "none (nothing to fly)"),
        (
            f"final:     altitude {fin['altitude_km']:.3f} km, e {fin['eccentricity']:.5f}, i "
            f"{fin['inclination_deg']:.4f} deg, RAAN {fin['raan_deg']:.4f} deg, mass {fin['m_kg']:.3f} kg"
        ),
        (
            f"deviation: dh {fin['delta_h_km']:+.3f} km, di {fin['delta_i_deg']:+.4f} deg, dRAAN "
            f"{fin['delta_raan_deg']:+.4f} deg"
        ),
    ]
    for s in d.get("steps", []):
        lines.append(
            f"step {s['name']}:  {s['status']} ({s['solver_status']}, {s['iterations']} iterations, {s['time_s']:.3f} "
            f"s): m_f {s['final_mass_kg']:.3f} kg, dh {s['delta_h_km']:+.3f} km, di {s['delta_i_deg']:+.4f} deg, dRAAN "
            f"{s['delta_raan_deg']:+.4f} deg"
        )
    return "\n".join(lines)


def _phase_text(p: dict) -> str:
    t0, tf = p["t_s"][0], p["t_s"][-1]
    if p["name"] == "coast":
        return f"coast to {tf:.2f} s"
    return f"{'ascent' if p['name'] == 'ascent' else 'orbit burn'} {t0:.2f}-{tf:.2f} s at {p['thrust_N']:.0f} N"


def bench_table(
    rows: list[dict], median_time_s: float, median_iterations: float, repeat: int, machine: dict, latency: dict
) -> str:
    """One line per reference case, then the medians, the latency and its split, and the machine."""
    hdr = (
        f"{'case':>4} {'type':>4} {'exp':>3} {'conv':>4} {'ver':>3} {'iter':>4} {'time s':>7} {'latency s':>9} "
        f"{'build ms/it':>11} {'conic ms/it':>11} "
        f"{'verif ms':>8} {'m_f kg':>7} {'dh km':>8} {'di deg':>8} {'dRAAN deg':>9} {'ver dr m':>8} {'ver dv m/s':>10}"
    )
    lines = [hdr]
    for r in rows:
        lines.append(
            f"{r['case']:>4} {r['orbit_type']:>4} {r['expected']:>3} {str(r['converged'])[0]:>4} "
            f"{str(r['verified'])[0]:>3} {r['iterations']:>4} {r['time_s']:>7.3f} {r['latency_s']:>9.3f} "
            f"{r['build_ms_per_it']:>11.2f} {r['conic_ms_per_it']:>11.2f} {r['verification_ms']:>8.1f} "
            f"{r['final_mass_kg']:>7.3f} {r['verified_dh_km']:>8.3f} {r['verified_di_deg']:>8.4f} "
            f"{r['verified_draan_deg']:>9.4f} {r['verify_dr_m']:>8.2f} {r['verify_dv_mps']:>10.4f}"
        )
    lines.append(
        f"median: {median_time_s:.3f} s, {median_iterations:g} iterations (median of {repeat} run(s) per case; "
        f"{machine['cpus']} CPUs, {machine['machine']}, Python {machine['python']})"
    )
    lines.append(latency_line(latency, f"{len(rows) * repeat} replans"))
    return "\n".join(lines)


def latency_line(s: dict, what: str) -> str:
    """Latency p50/p99 (request to verified plan) and the median of each part of its split, in ms."""
    return (
        f"latency: p50 {1e3 * s['latency_p50_s']:.1f} ms, p99 {1e3 * s['latency_p99_s']:.1f} ms over {what}; median "
        f"split: guess {1e3 * s['median_guess_s']:.1f}, build {1e3 * s['median_build_s']:.1f}, conic "
        f"{1e3 * s['median_conic_s']:.1f}, verification {1e3 * s['median_verification_s']:.1f}, other "
        f"{1e3 * s['median_other_s']:.1f} ms"
    )


def dataset_line(out, stats: dict, workers: int) -> str:
    if stats["solved"] == 0:
        return f"{out}: all {stats['shards']} shards already complete"
    return (
        f"{out}: {stats['solved']} solves in {stats['wall_s']:.1f} s on {workers} worker(s): "
        f"{stats['solves_per_s']:.2f} solves/s ({stats['solves_per_s_per_worker']:.2f} per worker); "
        f"{stats['already_done']} of {stats['shards']} shards were already there"
    )


def training_lines(rep: dict, out, neighbours_out, figure) -> str:
    return (
        f"trained on {rep['train']} faults ({rep['usable']} usable of {rep['records']}), tested on {rep['test']}: MAE "
        f"t2f {rep['test_mae_s'][0]:.2f} s, t3f {rep['test_mae_s'][1]:.2f} s; numpy vs torch "
        f"{rep['numpy_vs_torch_max_abs_s']:.2e} s; {rep['train_time_s']:.1f} s\n"
        f"model written to {out}"
        + (f", neighbour table to {neighbours_out}" if neighbours_out else "")
        + (f", figure to {figure}" if figure else "")
    )


def replay_line(r: dict) -> str:
    """One re-solved plan of a recording against the recorded one."""
    return (
        f"plan {r['plan_id']}: recorded {r['recorded']}, replanned {r['replanned']} "
        f"({'same' if r['same'] else 'DIFFERENT'}; {r['iterations']} iterations, {r['solve_time_s']:.3f} s)"
    )


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def montecarlo_table(s: dict) -> str:
    """A Monte Carlo run: per final decision the flights and the share that reached it, then the
    A-C total, the no-fault flights' reached-A share, replans, latency, wall time and figures."""
    run, w, nf, lat = s["run"], s["wall"], s["no_fault"], s["latency_ms"]
    lines = [
        (
            f"{run['guidance']} loop, faults {run['faults']}, dispersions {run['dispersions']}: {s['flights']} flights "
            f"(seed {run['seed']}) in {run['dir']}"
        ),
        f"{'decision':>8} {'flights':>7} {'reached':>7} {'reached %':>9}",
    ]
    rows = [*s["types"].items(), ("A-C", s["abc"])]
    lines += [f"{t:>8} {v['flights']:>7} {v['reached']:>7} {_num(v['reached_pct'], '.1f'):>9}" for t, v in rows]
    lines += [
        f"no-fault flights: {nf['flights']}, reached A: {nf['reached_a']} ({_num(nf['reached_a_pct'], '.1f')} %)",
        (
            f"replans per flight: mean {s['replans']['mean']:.1f}, max {s['replans']['max']}; failed replans: "
            f"{s['failed_replans']['total']} (in {s['failed_replans']['flights']} flights); latency p50 "
            f"{_num(lat['p50'], '.0f')} ms, max {_num(lat['max'], '.0f')} ms"
        ),
        *_compute_lines(s),
        (
            f"wall time: {w['wall_s']:.1f} s for {w['flights_flown']} new flights on {w['workers']} worker(s); "
            f"{w['flight_s_total']:.1f} s of flight time over all {s['flights']} flights"
        ),
    ]
    if "ceiling" in s:
        lines += ceiling_lines(s["ceiling"])
    if s.get("figures"):
        lines.append("figures: " + ", ".join(s["figures"]))
    return "\n".join(lines)


def _compute_lines(s: dict) -> list[str]:
    """The flight-computer budget of a run: compute scale, late plans, sim latency, the replans'
    compute per flight and the workers' peak memory (runs that hold them)."""
    if "sim_latency_s" not in s:
        return []
    sl, cs, late = s["sim_latency_s"], s["compute_s_per_flight"], s["late_plans"]
    step = s.get("switch_deg", {})
    return [
        (
            f"compute scale {s['run'].get('compute_scale', 1.0):g}: sim latency p50 {_num(sl['p50'], '.2f')} s, p99 "
            f"{_num(sl['p99'], '.2f')} s; late plans {late['total']} (in {late['flights']} flights); replans' compute "
            f"per flight p50 {_num(cs['p50'], '.2f')} s, max {_num(cs['max'], '.2f')} s; worker peak memory "
            f"{_num(s['peak_rss_mb'], '.0f')} MB"
        ),
        (
            f"plan-switch direction step p50 {_num(step.get('p50'), '.3f')} deg, p99 {_num(step.get('p99'), '.3f')} "
            f"deg, max {_num(step.get('max'), '.3f')} deg"
        ),
    ]


def ceiling_lines(c: dict) -> list[str]:
    """The ceiling of a Monte Carlo run: how many flights achieved it, the no-fault flights' A, and
    the confusion table (rows: the ceiling type, columns: the type achieved)."""
    nf = c["no_fault_ceiling_a"]
    types = list(c["confusion"])
    lines = [
        f"ceiling attained: {c['attained']} of {c['flights']} flights ({_num(c['attained_pct'], '.1f')} %)"
        + (f"; {c['without']} without a ceiling" if c["without"] else ""),
        (
            f"no-fault flights whose ceiling is A: {nf['flights']}, reached A: {nf['reached_a']} "
            f"({_num(nf['reached_a_pct'], '.1f')} %)"
        ),
        f"{'ceiling':>8} " + " ".join(f"{t:>6}" for t in types) + "   (achieved)",
    ]
    lines += [f"{ct:>8} " + " ".join(f"{row[t]:>6}" for t in types) for ct, row in c["confusion"].items()]
    return lines
