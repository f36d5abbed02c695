"""The neighbour warm start: a table of solved faults and the locally weighted linear fit over the
ones nearest in (t_fail, eta) that gives the whole guess (:mod:`.warmstart` describes it).

The table keeps each plan's thrust-direction profiles as truncated Chebyshev series per burn
(:func:`chebyshev_compress`, :func:`chebyshev_expand`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as C

from ..mcpi.chebyshev import ChebOps
from ..scp.guess import Guess
from ..scp.problem import PhaseSetup
from .data_files import DATA_DIR
from .nominal_track import NominalTrack
from .warmstart_features import MODEL_FORMAT, fault_features, feasible_times

DEFAULT_NEIGHBOURS = DATA_DIR / "warmstart_neighbours.npz"
STATE_FIT_K = 32  # neighbours (at least) of a fit linear in (t_fail, eta) and the 7 state deviations (10 unknowns)


def chebyshev_compress(u_nodes: np.ndarray, degree: int) -> np.ndarray:
    """[N+1, 3] node values at CGL points -> [degree+1, 3] Chebyshev coefficients (truncated)."""
    n = len(u_nodes) - 1
    from ..mcpi.chebyshev import values_to_coefficients

    return (values_to_coefficients(n) @ u_nodes)[: degree + 1]


def chebyshev_expand(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    return np.stack([C.chebval(tau, coeffs[:, k]) for k in range(coeffs.shape[1])], axis=1)


class NeighbourWarmStart:
    name = "neighbour"

    def __init__(self, path: str | Path = DEFAULT_NEIGHBOURS, k: int = 8):
        if k < 1:
            raise ValueError(f"neighbour count k must be at least 1, got {k}")
        self.path = Path(path)
        self.k = int(k)
        self.error = ""
        self.tree = None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("format") != MODEL_FORMAT:
                    raise ValueError(f"format {meta.get('format')} is not {MODEL_FORMAT}")
                self.x = z["x"]
                self.coast = z["coast_s"]
                self.burn = z["burn_s"]
                self.c1 = z["u1_cheb"].astype(float)
                self.c3 = z["u3_cheb"].astype(float)
                # a table solved on dispersed states (dataset --state-dispersion) also holds each
                # entry's deviation from the nominal and the nominal itself (older tables: neither)
                self.dev = z["dev"].astype(float) if "dev" in z.files else None
                self.track = NominalTrack.from_arrays(z) if "nominal_x" in z.files else None
                # a table whose C entries hold their circularised plans (P2's guess) besides their
                # SJTR plans (older tables: one plan per entry, the final one, for both solves)
                self.rescue = self._rescue_arrays(z) if "rescue_index" in z.files else None
            from scipy.spatial import cKDTree

            self.mean = self.x.mean(axis=0)
            self.std = self.x.std(axis=0) + 1e-12
            self.x_min, self.x_max = self.x.min(axis=0), self.x.max(axis=0)
            if self.dev is not None:
                # the deviations the dataset dispersed (a zero sigma leaves its column constant)
                self.dev_cols = np.flatnonzero(self.dev.std(axis=0) > 0.0)
                self.dev = self.dev[:, self.dev_cols] if self.track is not None and self.dev_cols.size else None
                self.dev_scale = self.dev.std(axis=0) if self.dev is not None else None
            # the solution is a function of (t_fail, eta): neighbours and fit in those two z-scores
            self.z = (self.x[:, 7:9] - self.mean[7:9]) / self.std[7:9]
            self.tree = cKDTree(self.z)
            self.k = min(self.k, len(self.x))
            self.k_state = min(max(self.k, STATE_FIT_K), len(self.x))
        except FileNotFoundError:
            self.error = f"warm-start neighbour table {self.path} not found"
        except (ValueError, KeyError, OSError) as exc:
            self.error = f"warm-start neighbour table {self.path} unusable: {exc}"

    def _rescue_arrays(self, z) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(coast, burn, c1, c3) of every entry's final plan: its circularised one where the table
        holds one (``rescue_index``), else its SJTR plan."""
        i = z["rescue_index"]
        coast, burn, c1, c3 = self.coast.copy(), self.burn.copy(), self.c1.copy(), self.c3.copy()
        coast[i], burn[i], c1[i], c3[i] = (
            z["rescue_coast_s"],
            z["rescue_burn_s"],
            z["rescue_u1_cheb"],
            z["rescue_u3_cheb"],
        )
        return coast, burn, c1, c3

    @staticmethod
    def save(
        path: str | Path,
        x,
        coast,
        burn,
        u1_nodes,
        u3_nodes,
        degree: int,
        meta: dict,
        dev=None,
        track: NominalTrack | None = None,
        rescue=None,
    ) -> None:
        """Write a table of SJTR plans; ``dev`` [n, 7] (each entry's deviation from the nominal,
        SI) and ``track`` (that nominal) make the fit linear in the query state's deviation too;
        ``rescue`` = (coast, burn, u1_nodes, u3_nodes) of the final plans, kept where they differ
        (the P2 rescues of C decisions) as the P2 rescue's guess."""
        c1 = np.stack([chebyshev_compress(u, degree) for u in u1_nodes]).astype(np.float32)
        c3 = np.stack([chebyshev_compress(u, degree) for u in u3_nodes]).astype(np.float32)
        arrays: dict[str, Any] = {
            "meta": np.array(json.dumps(dict(meta, format=MODEL_FORMAT, degree=degree))),
            "x": np.asarray(x, float),
            "coast_s": np.asarray(coast, float),
            "burn_s": np.asarray(burn, float),
            "u1_cheb": c1,
            "u3_cheb": c3,
        }
        if dev is not None and track is not None:
            arrays |= {"dev": np.asarray(dev, np.float32), **track.arrays()}
        if rescue is not None:
            rc, rb, r1, r3 = (np.asarray(a) for a in rescue)
            i = np.flatnonzero(
                (np.abs(rc - np.asarray(coast)) > 1e-9)
                | (np.abs(rb - np.asarray(burn)) > 1e-9)
                | np.any(np.abs(r3 - np.asarray(u3_nodes)) > 1e-9, axis=(1, 2))
            )
            arrays |= {
                "rescue_index": i,
                "rescue_coast_s": rc[i].astype(float),
                "rescue_burn_s": rb[i].astype(float),
                "rescue_u1_cheb": np.stack([chebyshev_compress(u, degree) for u in r1[i]]).astype(np.float32)
                if i.size
                else np.zeros((0,) + c1.shape[1:], np.float32),
                "rescue_u3_cheb": np.stack([chebyshev_compress(u, degree) for u in r3[i]]).astype(np.float32)
                if i.size
                else np.zeros((0,) + c3.shape[1:], np.float32),
            }
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, **arrays)
        tmp.replace(path)

    def guess(self, ps: PhaseSetup, ops: ChebOps) -> tuple[Guess | None, str]:
        if self.tree is None:
            return None, self.error
        x = fault_features(ps)
        # the fit reads (t_fail, eta) only, so only they must lie in the table's range (a replan
        # from a state flown on after the fault has a state no table entry has)
        span = (self.x_max - self.x_min)[7:9]
        if np.any(x[7:9] < self.x_min[7:9] - 0.02 * span) or np.any(x[7:9] > self.x_max[7:9] + 0.02 * span):
            return None, f"(t_fail, eta) = ({x[7]:.2f} s, {x[8]:.3f}) outside the range of the neighbour table"
        dev = self.track.deviation(ps.fault) if self.dev is not None and self.track is not None else None
        fits = self.fit(x[7:9], dev[self.dev_cols] if dev is not None else None, with_rescue=self.rescue is not None)
        main = self._guess(ps, ops, *fits[:4])
        if main is None:
            return None, "neighbour fit gave no usable thrust direction"
        if len(fits) > 4:
            main.rescue = self._guess(ps, ops, *fits[4:])
        return main, ""

    @staticmethod
    def _guess(
        ps: PhaseSetup, ops: ChebOps, coast: float, burn_s: float, c1: np.ndarray, c3: np.ndarray
    ) -> Guess | None:
        """A close guess from fitted durations (s) and profiles; None if a direction vanishes."""
        sc = ps.scale
        # the table's ascent runs from t_fail to burn-out; this replan's from its own start t0 >=
        # t_fail to the same burn-out (the propellant flow since the fault is the same): its CGL
        # nodes sit on the tail [a, 1] of the table's interval
        f = ps.fault
        lead = max(f.t - f.t_fail, 0.0) / sc.time
        a = lead / (lead + ps.t1)
        u1 = chebyshev_expand(c1, -1.0 + 2.0 * (a + (1.0 - a) * (ops.tau + 1.0) / 2.0))
        u3 = chebyshev_expand(c3, ops.tau)
        n1, n3 = np.linalg.norm(u1, axis=1, keepdims=True), np.linalg.norm(u3, axis=1, keepdims=True)
        if not (np.all(np.isfinite(u1)) and np.all(np.isfinite(u3)) and n1.min() > 1e-6 and n3.min() > 1e-6):
            return None
        t2, t3 = feasible_times(ps, ps.t1 + coast / sc.time, burn_s / sc.time)
        return Guess(u1=u1 / n1, u3=u3 / n3, t2=t2, t3=t3, close=True)

    def fit(self, te: np.ndarray, dev: np.ndarray | None = None, with_rescue: bool = False) -> tuple:
        """(coast s, burn s, ascent and orbit-burn Chebyshev coefficients) at (t_fail s, eta) and,
        for a table solved on dispersed states, the query's deviation ``dev`` from the nominal (the
        table's dispersed components, ``dev_cols`` of the 7). ``with_rescue``: the same four of
        the entries' final plans follow (the P2 rescue's guess; one regression for both).

        Locally weighted linear regression over the nearest table entries in z-scored
        (t_fail, eta), tricube weights on that distance: exact for data linear in the inputs, so
        the guess follows the solution between table points instead of jumping to the nearest.
        With ``dev``, the regression is also linear in the entries' deviations less the query's
        (scaled by their spread), over ``STATE_FIT_K`` entries: the table's own first-order answer
        to "how does the solution move with the state". Falls back to the nearest entry when the
        neighbourhood is degenerate.
        """
        assert self.tree is not None
        use_dev = dev is not None and self.dev is not None
        zq = (te - self.mean[7:9]) / self.std[7:9]
        d, idx = self.tree.query(zq, k=self.k_state if use_dev else self.k)
        idx = np.atleast_1d(idx)
        d = np.atleast_1d(d)
        nc1, width = self.c1[0].size, 2 + self.c1[0].size + self.c3[0].size
        sets = [(self.coast, self.burn, self.c1, self.c3)] + (
            [self.rescue] if with_rescue and self.rescue is not None else []
        )
        Y = np.concatenate(
            [
                np.concatenate(
                    [co[idx, None], bu[idx, None], c1[idx].reshape(len(idx), -1), c3[idx].reshape(len(idx), -1)], axis=1
                )
                for co, bu, c1, c3 in sets
            ],
            axis=1,
        )
        y = Y[0]
        columns = [np.ones((len(idx), 1)), self.z[idx] - zq]
        if dev is not None and self.dev is not None:
            columns.append((self.dev[idx] - dev) / self.dev_scale)
        A = np.concatenate(columns, axis=1)
        if len(idx) >= (2 * A.shape[1] if use_dev else 4):
            h = 1.0001 * float(d.max()) + 1e-12
            w = (1.0 - (d / h) ** 3) ** 3
            M = A.T @ (w[:, None] * A)
            if np.linalg.cond(M) < 1e8:
                y = np.linalg.solve(M, A.T @ (w[:, None] * Y))[0]
        out: tuple = ()
        for k in range(len(sets)):
            b = y[k * width : (k + 1) * width]
            out += (
                float(b[0]),
                float(b[1]),
                b[2 : 2 + nc1].reshape(self.c1[0].shape),
                b[2 + nc1 :].reshape(self.c3[0].shape),
            )
        return out
