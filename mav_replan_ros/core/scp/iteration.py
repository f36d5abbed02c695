"""One SCP iteration (Section III-B): linearise, solve the subproblem, judge the step.

At the iterate Lambda^k: the terminal sensitivities (eq. 27-28), the subproblem (eq. 27, 29-31) and its
answer, clipped feasible; the model's predicted merit against the propagated one; stationarity
of the model; a second-order correction when the ratio disappoints; then accept or reject, and
adapt the trust region, the proximal weight and the curvature correction (:mod:`.curvature`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..config.params import SolverParams, VerificationParams
from ..mcpi.picard import PicardDivergence
from ..model.dynamics import Scaling
from .curvature import CurvatureCorrection
from .problem import PhaseSetup
from .slew import Slew
from .step import project, second_order_correction, small_step
from .subproblem import ConicAnswer, Subproblem, SubproblemStructure
from .terminal import TerminalSpec
from .time_curvature import TimeCurvature
from .trajectory import Trajectory, TrajectoryModel, throttle_loss
from .trust_region import ProximalWeight, TrustRegion


@dataclass
class IterationRecord:
    merit: float
    predicted: float
    ratio: float
    accepted: bool
    radius_u: float
    radius_t_s: float
    build_s: float
    solve_s: float
    conic_iterations: int
    status: str  # Clarabel's status name


@dataclass
class Outcome:
    """What one iteration ended with: its record, the accepted iterate (None: keep the current
    one) and, when it ends the solve, the solve's status and message."""

    record: IterationRecord
    z: np.ndarray | None = None
    traj: Trajectory | None = None
    status: str = ""
    message: str = ""


def row_tolerances(spec: TerminalSpec, ver: VerificationParams, sc: Scaling) -> np.ndarray:
    """Each terminal row's verification tolerance in the row's own units (nondimensional)."""
    per_kind = {"length": ver.position_tol / sc.length, "speed": ver.velocity_tol / sc.speed, "angle": ver.angle_tol}
    return np.array([per_kind[k] for k in spec.kinds])


def full_thrust(sol: SolverParams, ops, traj: Trajectory, sc: Scaling) -> bool:
    """Whether a trajectory flies at full thrust to within ``stationary.physical`` (a tenth) of
    the verification's velocity tolerance of lost speed (:func:`.trajectory.throttle_loss`;
    always, with that fraction 0)."""
    return (
        sol.physical_stationary <= 0.0
        or throttle_loss(ops, traj) * sc.speed <= sol.physical_stationary * sol.verification.velocity_tol
    )


def _ratio(merit: float, actual: float, pred_red: float) -> float:
    """Actual over predicted merit reduction (-1 where the model predicts none)."""
    return (merit - actual) / pred_red if pred_red > 0 else -1.0


class Search:
    """The iterations of one replan: the subproblem, trust region, proximal weight and slew box
    (:mod:`.slew`; none by default) they share."""

    def __init__(
        self,
        model: TrajectoryModel,
        structure: SubproblemStructure,
        ps: PhaseSetup,
        region: TrustRegion,
        deadline: float,
        slew: Slew | None = None,
    ):
        self.model, self.lay, self.ps, self.region, self.deadline = model, structure.layout, ps, region, deadline
        self.sol: SolverParams = model.sol
        self.slew = slew or Slew.none()
        self.sub = Subproblem(structure, self.slew)
        self.prox = ProximalWeight(self.sol)
        self.burn_cap = structure.spec.burn_cap(ps, self.sol.p4_burn_share)
        self.row_tol = row_tolerances(structure.spec, self.sol.verification, ps.scale)
        self.curvature = CurvatureCorrection(self.sol.curvature_max)
        # from a close guess only: from a cold one the linear model's long time steps are what finds
        # the better coast (docs/method.md, "The trust region and the step")
        self.time_curvature = TimeCurvature(
            self.lay.has_coast,
            self.sol.tol.time / ps.scale.time,
            self.sol.time_curvature_shift,
            self.sol.time_curvature and region.close,
        )
        self.moved = False  # an accepted step has moved the iterate from the guess

    def iterate(self, z: np.ndarray, traj: Trajectory) -> Outcome:
        """One subproblem at iterate (z, traj); an unusable answer shrinks the region."""
        tb = time.perf_counter()
        D = self.model.terminal_jacobian(self.ps, traj)
        self.time_curvature.observe(z[self.lay.times], D[:, self.lay.times])
        radii = self.region.radii(self.lay)
        self.sub.refresh(
            D,
            traj.phi,
            z,
            radii,
            self.ps.t2_min,
            self.burn_cap,
            *self.prox.weights(traj.merit),
            self.curvature.weights(),
            self.time_curvature.hessian(),
        )
        ans = self.sub.solve(self.deadline - time.perf_counter())
        if ans.usable:
            self.curvature.observe(ans.cone_multipliers)
            return self._judge(z, traj, D, radii, ans, tb)
        return self._not_taken(
            self._record(tb, ans, traj.merit), "subproblem_failed", f"conic subproblem ended with {ans.name}"
        )

    def _judge(
        self, z: np.ndarray, traj: Trajectory, D: np.ndarray, radii: np.ndarray, ans: ConicAnswer, tb: float
    ) -> Outcome:
        """The ratio test on the candidate step, after stationarity and a second-order correction.

        Stationarity and a negligible step end the solve at the current iterate. At an iterate an
        accepted step has reached (a propagated candidate that passed the ratio test) they are
        judged on the model alone, before the step is propagated, so the last iteration of a
        solve that moved propagates nothing (one MCPI pass over the phases saved per replan). At
        the guess itself they need the candidate to propagate: a model whose every step diverges
        shows no stationarity. Past the guess the iterate was reached by a propagated, accepted
        step, and whether a step the model calls negligible would diverge is not asked (the plan
        is the iterate, not the step)."""
        lay, ps = self.lay, self.ps
        z_new = project(lay, ans.x[lay.controls], z, radii, ps.t2_min, self.burn_cap, self.slew)
        phi_model = traj.phi + D @ (z_new - z)
        predicted = self.sub.model_merit(ans.x, phi_model)
        pred_red = traj.merit - predicted
        edge = self.region.at_edge(z_new - z, lay)
        tr_limited = any(edge)
        done = self._stationary(traj.merit, pred_red, tr_limited) or self.negligible(
            z, z_new, traj, phi_model, edge, self.sub.correction_gain(ans.x)
        )
        traj_new = None if done and self.moved else self._propagate(z_new, traj)
        if done and (self.moved or traj_new is not None):
            return Outcome(self._record(tb, ans, traj.merit, predicted), status="converged")
        actual = traj_new.merit if traj_new is not None else np.inf
        ratio = _ratio(traj.merit, actual, pred_red)
        if ratio < self.region.p.grow_ratio and traj_new is not None:
            corrected = self._correct(D, phi_model, z_new, traj_new)
            if corrected is not None and corrected[1].merit < actual:
                z_new, traj_new = corrected
                actual = traj_new.merit
                ratio = _ratio(traj.merit, actual, pred_red)
        accepted = traj_new is not None and ratio >= self.region.p.accept_ratio
        self.curvature.adapt(ratio, accepted, not edge[0])
        record = self._record(tb, ans, traj.merit, predicted, ratio, accepted)
        if not accepted:
            self.prox.rejected()
            return self._not_taken(record, "stalled", "trust region collapsed without an acceptable step")
        assert traj_new is not None  # an accepted step has a propagated trajectory
        self.time_curvature.step_accepted(z[lay.times], D[:, lay.times], ans.row_multipliers)
        done = self._accept(z_new - z, traj, traj_new, ratio) or self.early_exit(
            traj_new.merit, ratio, pred_red, tr_limited
        )
        return Outcome(record, z_new, traj_new, status="converged" if done else "")

    def _not_taken(self, record: IterationRecord, status: str, message: str) -> Outcome:
        """No step this iteration: shrink the region; once it has collapsed the solve ends so."""
        self.region.shrink()
        if self.region.collapsed:
            return Outcome(record, status=status, message=message)
        return Outcome(record)

    def _correct(
        self, D: np.ndarray, phi_model: np.ndarray, z: np.ndarray, traj: Trajectory
    ) -> tuple[np.ndarray, Trajectory] | None:
        """Second-order correction (Maratos effect): pull the rows the model held at zero back
        onto phi = 0 with a least-change step on the |u| = 1 spheres; None if there are none or
        the corrected step cannot be propagated."""
        active = self.sub.pen & (np.abs(phi_model) <= 1e-8)
        if not np.any(active):
            return None
        zc = second_order_correction(self.lay, D[active], z, traj.phi[active], self.ps.t2_min)
        zc = self.slew.clamp(zc) if zc is not None else None
        traj_c = self._propagate(zc, traj) if zc is not None else None
        return None if zc is None or traj_c is None else (zc, traj_c)

    def _accept(self, step: np.ndarray, traj: Trajectory, traj_new: Trajectory, ratio: float) -> bool:
        """Adapt the step control to an accepted step; True if it passes the paper's test."""
        done = small_step(self.lay, self.sol.tol, self.ps.scale, traj, traj_new, step)
        self.moved = True
        very_good = ratio > self.region.p.grow_ratio
        self.prox.accepted(very_good)
        self.region.accepted(step, self.lay, very_good)
        return done

    def _threshold(self, merit: float) -> float:
        """A merit gain below this is no gain (stationary tolerance)."""
        return self.sol.stationary_abs + self.sol.stationary_rel * abs(merit)

    def _stationary(self, merit: float, pred_red: float, tr_limited: bool) -> bool:
        """The model sees nothing left to gain: a stationary point of the penalised problem.

        A small gain from a step the trust region cut short is no such sign: the model is
        convex, so only a step inside the region, or none, shows stationarity -- unless the gain
        is below what the conic solve resolves at all (the subproblem's own accuracy).
        """
        unresolvable = pred_red <= max(self.sol.conic_tol, 1e-12) * max(1.0, abs(merit))
        return pred_red <= self._threshold(merit) and (not tr_limited or unresolvable)

    def negligible(
        self,
        z: np.ndarray,
        z_new: np.ndarray,
        traj: Trajectory,
        phi_model: np.ndarray,
        edge: tuple[bool, bool],
        correction_gain: float,
    ) -> bool:
        """The model's step changes nothing the plan's own accuracy can tell apart: the burn's
        length by less than the paper's time tolerance, every terminal row by less than
        ``physical`` (a tenth) of the verification tolerance of its kind; and the iterate flies at
        full thrust (:func:`full_thrust`). And the curvature correction's own term (:mod:`.curvature`)
        gains no more than such changes of the objective are worth (:meth:`gain_allowance`): it
        gains along the thrust sphere where no terminal row shows it, and a P2 rescue whose
        correction was capped at 0.5 stopped 2.4 km below its orbit on a step whose rows moved by
        metres.

        ``edge``: whether the step's u part and its time part reached the trust region's boundary
        (:meth:`.trust_region.TrustRegion.at_edge`). A step cut short counts too, the model then
        seeing no more than that to gain within the region, with two guards. The cut part's
        radius must be no smaller than the paper's tolerance for it (control 1e-3, time 0.1 s),
        since a region shrunk that far by rejected steps shows nothing. And when the times are
        cut, the burn's length must move by less than ``physical`` of the time tolerance: a burn
        still lengthening at the edge may want to go on (P4, which maximises the final mass,
        stopped 0.1 kg short on case 1 without this guard; a burn at its propellant bound, as in
        B and C plans, does not move). Without this test the penalised merit (1e7 per unit of
        row) keeps a met plan iterating on millimetres, or an unreachable orbit's slacks on
        metres, long after the plan has stopped changing (docs/method.md, "Convergence").
        """
        frac, tol, sc = self.sol.physical_stationary, self.sol.tol, self.ps.scale
        u_edge, t_edge = edge
        if frac <= 0.0 or u_edge and self.region.du < tol.control or t_edge and self.region.dt_s < tol.time:
            return False
        lay = self.lay
        t2 = (lambda x: x[lay.t2]) if lay.t2 is not None else (lambda x: 0.0)
        burn_change = abs((z_new[lay.t3] - t2(z_new)) - (z[lay.t3] - t2(z))) * sc.time
        rows_ok = bool(np.all(np.abs(phi_model - traj.phi) <= self.row_fractions(traj.phi) * self.row_tol))
        return (
            burn_change <= tol.time * (frac if t_edge else 1.0)
            and rows_ok
            and correction_gain <= self.gain_allowance(traj.phi)
            and full_thrust(self.sol, self.model.ops, traj, sc)
        )

    def gain_allowance(self, phi: np.ndarray) -> float:
        """What the objective's negligible changes are worth (nondimensional merit): each
        objective row's fraction of its tolerance (:meth:`row_fractions`) at its linear cost,
        and the time tolerance of burn at the time cost. Without an objective row (P3-P5) no
        bound: there the penalised rows' negligible changes are worth far more than the
        correction gains (1e7 per unit of row), and P3's time cost is a tie-break of 1e-3."""
        spec = self.model.spec
        obj = spec.objective_rows
        if not obj.any():
            return np.inf
        worth = float(np.abs(spec.linear[obj]) @ (self.row_fractions(phi)[obj] * self.row_tol[obj]))
        return worth + abs(spec.time_cost) * self.sol.tol.time / self.ps.scale.time

    def row_fractions(self, phi: np.ndarray) -> np.ndarray:
        """Each terminal row's fraction of its tolerance in :meth:`negligible`: ``stationary.physical``,
        and ``stationary.objective`` for an objective row while ``phi`` lies at least
        ``stationary.decision_margin_km`` from every decision value
        (:meth:`.terminal.TerminalSpec.decision_distance`; the radius row is over a*, so times
        a* is metres). An objective decides nothing there; what resolving it further buys is
        the last few hundred metres of P2's altitude, a step of ~0.8 of the last at a time."""
        spec, sol = self.model.spec, self.sol
        frac = np.full(spec.n, sol.physical_stationary)
        # a problem that names no decision values is never resolved coarsely (P2 built without them)
        if (
            spec.decision_values
            and spec.decision_distance(phi) * self.ps.a_star * self.ps.scale.length >= sol.decision_margin
        ):
            frac[spec.objective_rows] = sol.objective_stationary
        return frac

    def early_exit(self, merit_new: float, ratio: float, pred_red: float, tr_limited: bool) -> bool:
        """An interior step to the model's own minimiser, and the model was right about it to
        within the stationary threshold: what is left to gain is below that threshold too, and
        the next subproblem could only confirm stationarity.

        Not for a problem with an objective row (P2's radius, a linear cost): there an interior u
        step is one the ball |u| <= 1 cut short (the curvature it lends the model, which the merit
        does not have), not the merit's minimiser. With the time curvature making P2's time steps
        interior too, a cold rescue stopped so after 5 of its 17 iterations, 3.9 km low."""
        if not self.sol.early_exit or tr_limited or self.model.spec.objective_rows.any():
            return False
        return abs(1.0 - ratio) * pred_red <= self._threshold(merit_new)

    def _propagate(self, z: np.ndarray, around: Trajectory) -> Trajectory | None:
        """The trajectory of Lambda = z, Picard started from ``around``'s; None if it diverges."""
        try:
            return self.model.propagate(self.ps, *self.lay.unpack(z), guesses=[(p.r, p.v) for p in around.phases])
        except PicardDivergence:
            return None

    def _record(
        self,
        tb: float,
        ans: ConicAnswer,
        merit: float,
        predicted: float = np.nan,
        ratio: float = np.nan,
        accepted: bool = False,
    ) -> IterationRecord:
        """The iteration's record; its radii are those the subproblem used (before adaptation)."""
        return IterationRecord(
            merit=merit,
            predicted=predicted,
            ratio=ratio,
            accepted=accepted,
            radius_u=self.region.du,
            radius_t_s=self.region.dt_s,
            build_s=time.perf_counter() - tb - ans.solve_s,
            solve_s=ans.solve_s,
            conic_iterations=ans.iterations,
            status=ans.name,
        )
