"""Suboptimal joint trajectory replanning (SJTR), problem P5 of the paper (Section III-B).

Sequential convex programming over the MCPI discretisation: the states are eliminated (eq. 22-26)
and the variables are Lambda = (u1, u3, t2f, t3f) plus five slacks. Each subproblem is

    minimise   (t3f - t2f) + sum_i s_i                                         (eq. 15, 30)
    subject to |w_i (phi_i^k + dphi_i/dLambda (Lambda - Lambda^k))| <= s_i     (eq. 27, 29)
               ||u1_j|| <= 1, ||u3_j|| <= 1                                     (eq. 14)
               |Lambda - Lambda^k| <= delta                                     (eq. 31)
               t2f >= t1f + min_coast,  0 <= t3f - t2f <= burn_max       (burn_max: eq. 13)

with s_i = w_i Delta_i (the weighted slack, so the rows carry the weights; docs/problem.md,
'Choices where the paper is silent'). phi is dimensionless (see :mod:`..model.orbit`) and all
times, lengths and masses are nondimensional inside. It is solved with Clarabel; the sparsity
pattern is fixed, so the solver is set up once per replan and only its data change. The trust
region adapts by the ratio of actual to predicted reduction of
the merit (t3f - t2f) + sum_i w_i |phi_i|, and stops when successive accepted iterates differ by
less than the paper's tolerances (Section IV-A), or at a stationary point of the model.

Beyond the paper (each measured; see config/solver.yaml and docs/method.md): a proximal term, a
second-order correction, a smoothness term; a small initial trust region for a close guess
(``Guess.close``); subproblems at Clarabel tolerance ``clarabel.tol`` with the radial term
-eps uhat.u that keeps |u| = 1 tight; and stationarity declared below the subproblem accuracy.

The same engine solves the multi-step baseline's P4, P3 and P2 (see :mod:`.terminal`): only the
terminal functions, their costs and the propellant bound change. It also solves from a state in
the coast (Lambda = (u3, t2f, t3f)) or in the stage-2 burn (Lambda = (u3, t3f), t3f free): the
phase structure follows from the state (:class:`.problem.PhaseSetup`), and the layout and the
propagation follow the structure.

The parts: :mod:`.layout` (where each variable and row lives), :mod:`.subproblem` (the conic
program and its Clarabel solver), :mod:`.trust_region` (step-size control), :mod:`.trajectory`
(propagation, merit, sensitivities), :mod:`.step` (projection, correction, convergence test) and
:mod:`.iteration` (one iteration); this module holds the loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..config.params import Config
from ..mcpi.chebyshev import ChebOps, cheb_ops
from ..mcpi.picard import PicardDivergence
from .guess import Guess, cold_guess
from .iteration import IterationRecord, Search, full_thrust
from .layout import FULL, Layout
from .problem import FaultState, PhaseSetup
from .slew import Slew
from .subproblem import SubproblemStructure
from .terminal import TerminalSpec, sjtr_spec
from .trajectory import Trajectory, TrajectoryModel, throttle_loss
from .trust_region import TrustRegion

__all__ = ["IterationRecord", "SJTRResult", "SJTRSolver", "Trajectory"]


@dataclass
class SJTRResult:
    """Outcome of one SJTR solve. Times in seconds since launch; arrays nondimensional-free (SI).

    t1f is the replan start without an ascent still to fly, t2f too without a coast; u1 is then
    None. ``trajectory.phases`` holds the phases of ``setup.phases``.
    """

    status: str
    converged: bool
    iterations: int
    solve_time: float
    build_time: float
    conic_time: float
    setup: PhaseSetup
    u1: np.ndarray | None
    u3: np.ndarray
    t1f: float
    t2f: float
    t3f: float
    trajectory: Trajectory | None
    slacks: np.ndarray
    history: list[IterationRecord] = field(default_factory=list)
    message: str = ""


class SJTRSolver:
    """Reusable SCP solver for one configuration and one problem (default: SJTR's P5)."""

    def __init__(self, cfg: Config, spec: TerminalSpec | None = None):
        self.cfg = cfg
        self.spec = spec or sjtr_spec(cfg.solver.weights)
        self.ops: ChebOps = cheb_ops(cfg.solver.nodes)
        self._layouts: dict[tuple[str, ...], Layout] = {}
        self._structures: dict[tuple[str, ...], SubproblemStructure] = {}
        self.layout = self.layout_for(FULL)
        self.model = TrajectoryModel(self.ops, self.spec, cfg.solver)
        # called with each iteration's record and the count so far (progress reports: the Replan
        # action's feedback); None: nothing is called
        self.on_iteration: Callable[[IterationRecord, int], None] | None = None

    def layout_for(self, phases: tuple[str, ...]) -> Layout:
        """The subproblem layout for a phase structure (built once per structure)."""
        if phases not in self._layouts:
            self._layouts[phases] = Layout(len(self.ops.tau), int(self.spec.penalised.sum()), phases)
        return self._layouts[phases]

    def structure_for(self, phases: tuple[str, ...]) -> SubproblemStructure:
        """The subproblems' shared structure for a phase structure (built once per structure:
        about 2 ms a replan saved, measured at N = 30)."""
        if phases not in self._structures:
            lay = self.layout_for(phases)
            self._structures[phases] = SubproblemStructure(
                lay, self.spec, self.cfg.solver, self.model.smoothing_matrix(lay)
            )
        return self._structures[phases]

    def propagate(self, ps: PhaseSetup, u1, u3, t2, t3, guesses=None) -> Trajectory:
        """The phases still to fly, terminal functions and merit for Lambda = (u1, u3, t2, t3) (nd)."""
        return self.model.propagate(ps, u1, u3, t2, t3, guesses)

    def terminal_jacobian(self, ps: PhaseSetup, tr: Trajectory) -> np.ndarray:
        """d psi / d Lambda in the layout's column order: the linearisation of eq. 27 (exact chain rule)."""
        return self.model.terminal_jacobian(ps, tr)

    def solve(self, fault: FaultState, guess: Guess | None = None) -> SJTRResult:
        """Run SJTR from ``fault``; never raises for numerical trouble (the status says what ended it)."""
        t_start = time.perf_counter()
        sol = self.cfg.solver
        ps = PhaseSetup.build(self.cfg, fault)  # raises InputError for unusable input
        lay = self.layout_for(ps.phases)
        try:
            g = guess or cold_guess(ps, self.ops)
        except PicardDivergence as exc:  # the cold guess propagates its own ascent
            return self.make_result(ps, t_start, np.zeros(lay.nc), None, [], "propagation_failed", f"cold guess: {exc}")
        z = lay.pack(g.u1, g.u3, g.t2, g.t3)
        slew = Slew.build(lay, ps, self.ops, z)
        z = slew.clamp(z)  # the guess starts from the direction in force too
        try:
            traj = self.propagate(ps, *lay.unpack(z))
        except PicardDivergence as exc:
            return self.make_result(ps, t_start, z, None, [], "propagation_failed", str(exc))
        history: list[IterationRecord] = []
        z, traj, status, message = self._iterate(ps, z, traj, g.close, history, t_start, slew=slew)
        if status == "converged" and not full_thrust(sol, self.ops, traj, ps.scale):
            z, traj, status, message = self.restart_at_full_thrust(
                ps, z, traj, history, t_start, (z, traj, status, message), slew
            )
        return self.make_result(ps, t_start, z, traj, history, status, message)

    def _iterate(
        self,
        ps: PhaseSetup,
        z: np.ndarray,
        traj: Trajectory,
        close: bool,
        history: list[IterationRecord],
        t_start: float,
        cap: int | None = None,
        slew: Slew | None = None,
    ) -> tuple[np.ndarray, Trajectory, str, str]:
        """The SCP iterations from (z, traj) until a stop, the cap (``max_iterations`` unless
        smaller, counting ``history``, which each iteration's record joins) or the time budget:
        (z, traj, status, message)."""
        sol = self.cfg.solver
        cap = sol.max_iterations if cap is None else min(cap, sol.max_iterations)
        search = Search(
            self.model,
            self.structure_for(ps.phases),
            ps,
            TrustRegion(sol.trust, ps.scale.time, close),
            t_start + sol.time_budget,
            slew,
        )
        status, message = "max_iterations", f"no convergence in {sol.max_iterations} iterations"
        while len(history) < cap:
            if time.perf_counter() - t_start > sol.time_budget:
                status, message = "time_budget", f"time budget of {sol.time_budget:g} s spent"
                break
            out = search.iterate(z, traj)
            history.append(out.record)
            if self.on_iteration is not None:
                self.on_iteration(out.record, len(history))
            if out.z is not None and out.traj is not None:
                z, traj = out.z, out.traj
            if out.status:
                status, message = out.status, out.message
                break
        return z, traj, status, message

    def restart_at_full_thrust(
        self,
        ps: PhaseSetup,
        z: np.ndarray,
        traj: Trajectory,
        history: list[IterationRecord],
        t_start: float,
        kept,
        slew: Slew | None = None,
    ):
        """A converged iterate that still flies |u| < 1 (:func:`.iteration.full_thrust`), set to
        |u| = 1 with its orbit burn shortened by the speed the throttle lost, then iterated again
        from there; the restart's answer if it converges at full thrust, else ``kept``.

        The relaxation |u| <= 1 tightens only as the radial term pushes it, within the trust
        region: a type-A burn with its end free loses the merit little by |u| < 1, and 1-phase
        replans late in the burn stopped by the paper's small-step test at |u| down to 0.82,
        15 m/s from their re-integration (verification failed, the plan in force kept)."""
        lay = self.layout_for(ps.phases)
        zf = z.copy()
        u = zf[lay.u].reshape(-1, 3)
        zf[lay.u] = (u / np.linalg.norm(u, axis=1, keepdims=True)).ravel()
        zf = (slew or Slew.none()).clamp(zf)
        burn = traj.phases[-1]
        t2 = zf[lay.t2] if lay.t2 is not None else 0.0
        zf[lay.t3] = max(
            zf[lay.t3]
            - throttle_loss(self.ops, Trajectory([burn], traj.phi, traj.dphi_dx, traj.merit))
            * burn.m[-1]
            / burn.thrust,
            t2,
        )
        try:
            tf = self.propagate(ps, *lay.unpack(zf), guesses=[(p.r, p.v) for p in traj.phases])
        except PicardDivergence:
            return kept
        out = self._iterate(ps, zf, tf, True, history, t_start, len(history) + self.cfg.solver.restart_iterations, slew)
        return out if out[2] == "converged" and full_thrust(self.cfg.solver, self.ops, out[1], ps.scale) else kept

    def make_result(
        self,
        ps: PhaseSetup,
        t_start: float,
        z: np.ndarray,
        traj: Trajectory | None,
        history: list[IterationRecord],
        status: str,
        message: str,
    ) -> SJTRResult:
        """The solve's answer at iterate ``z`` (its trajectory ``traj``, None if it never
        propagated), with ``history``'s iterations and the solve's times since ``t_start``."""
        u1, u3, t2, t3 = self.layout_for(ps.phases).unpack(z)
        sc, t0 = ps.scale, ps.fault.t
        return SJTRResult(
            status=status,
            converged=status == "converged",
            iterations=len(history),
            solve_time=time.perf_counter() - t_start,
            build_time=float(sum(h.build_s for h in history)),
            conic_time=float(sum(h.solve_s for h in history)),
            setup=ps,
            u1=u1.copy() if u1 is not None else None,
            u3=u3.copy(),
            t1f=t0 + ps.t1 * sc.time,
            t2f=t0 + t2 * sc.time,
            t3f=t0 + t3 * sc.time,
            trajectory=traj,
            slacks=np.abs(traj.phi) if traj is not None else np.full(self.spec.n, np.nan),
            history=history,
            message=message,
        )
