"""Learned warm starts for SJTR (paper Section III-C, and beyond it), evaluated with numpy only.

- :class:`NetworkWarmStart` (here): the paper's network, alpha = [x_fail (7), t_fail, eta] ->
  beta = [t2f, t3f] (eq. 32-33), two hidden layers of sigmoid units, z-score normalisation; its
  weights come from a small versioned ``.npz`` (written by ``mav-replan train``), so onboard
  inference needs no torch. Controls are the cold-start ones.
- :class:`~.warmstart_neighbours.NeighbourWarmStart` (:mod:`.warmstart_neighbours`): the solved
  faults of a dataset nearest in (t_fail, eta) give the whole guess: coast and burn durations and
  thrust-direction profiles, by a locally weighted linear fit over the k nearest (k = 1: the
  nearest one as it is) -- for a table solved on dispersed states, over max(k, STATE_FIT_K) and
  linear in the state's deviation too. Profiles are kept as truncated Chebyshev series per burn
  (they are smooth), so a 10 000-fault table is a few MB, and the fit is linear in the
  coefficients. A replan from a state after the fault (the closed loop's look-ahead) takes the
  tail of the ascent profile from the replan time on.

Each returns a :class:`~.guess.Guess` or ``None`` with the reason (missing file, input outside
the training range), and :func:`make_guess` falls back to the cold start, logging why.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..mcpi.chebyshev import ChebOps
from ..scp.guess import Guess, cold_guess
from ..scp.problem import PhaseSetup
from .data_files import DATA_DIR
from .warmstart_features import MODEL_FORMAT, fault_features, feasible_times
from .warmstart_neighbours import DEFAULT_NEIGHBOURS, NeighbourWarmStart

log = logging.getLogger("mav_replan_ros.warmstart")
DEFAULT_MODEL = DATA_DIR / "warmstart_network.npz"


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))  # overflow-free logistic


@dataclass
class MLP:
    """Fully connected network with sigmoid hidden layers and z-scored inputs/outputs."""

    weights: list[np.ndarray]  # W_k [in, out]
    biases: list[np.ndarray]
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    x_min: np.ndarray
    x_max: np.ndarray
    meta: dict

    def predict(self, x: np.ndarray) -> np.ndarray:
        """[M, 9] or [9] inputs (SI) -> [M, 2] or [2] outputs (s)."""
        x = np.asarray(x, float)
        single = x.ndim == 1
        h = (np.atleast_2d(x) - self.x_mean) / self.x_std
        for W, b in zip(self.weights[:-1], self.biases[:-1]):
            h = _sigmoid(h @ W + b)
        y = (h @ self.weights[-1] + self.biases[-1]) * self.y_std + self.y_mean
        return y[0] if single else y

    def in_range(self, x: np.ndarray, margin: float = 0.02) -> tuple[bool, str]:
        span = self.x_max - self.x_min
        lo, hi = self.x_min - margin * span, self.x_max + margin * span
        bad = [i for i in range(len(x)) if not lo[i] <= x[i] <= hi[i]]
        if bad:
            names = self.meta.get("inputs", [str(i) for i in range(len(x))])
            return False, "input outside the training range: " + ", ".join(
                f"{names[i]}={x[i]:.6g} not in [{lo[i]:.6g}, {hi[i]:.6g}]" for i in bad
            )
        return True, ""

    def save(self, path: str | Path) -> None:
        arrays = {f"W{k}": w for k, w in enumerate(self.weights)} | {f"b{k}": b for k, b in enumerate(self.biases)}
        arrays |= {
            "x_mean": self.x_mean,
            "x_std": self.x_std,
            "y_mean": self.y_mean,
            "y_std": self.y_std,
            "x_min": self.x_min,
            "x_max": self.x_max,
        }
        meta = dict(self.meta, format=MODEL_FORMAT, layers=len(self.weights))
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]  # keys are W*/b*/x_*/y_*
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> MLP:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != MODEL_FORMAT:
                raise ValueError(f"model format {meta.get('format')} is not {MODEL_FORMAT}")
            n = int(meta["layers"])
            return cls(
                weights=[z[f"W{k}"] for k in range(n)],
                biases=[z[f"b{k}"] for k in range(n)],
                x_mean=z["x_mean"],
                x_std=z["x_std"],
                y_mean=z["y_mean"],
                y_std=z["y_std"],
                x_min=z["x_min"],
                x_max=z["x_max"],
                meta=meta,
            )


def _times_guess(ps: PhaseSetup, base: Guess, t2_abs: float, t3_abs: float) -> Guess:
    """Replace a guess's phase end times (absolute seconds) by feasible nondimensional ones."""
    sc = ps.scale
    t2, t3 = feasible_times(ps, (t2_abs - ps.fault.t) / sc.time, (t3_abs - t2_abs) / sc.time)
    return Guess(u1=base.u1, u3=base.u3, t2=t2, t3=t3)


class NetworkWarmStart:
    name = "network"

    def __init__(self, path: str | Path = DEFAULT_MODEL):
        self.path = Path(path)
        self.model: MLP | None = None
        self.error = ""
        try:
            self.model = MLP.load(self.path)
        except FileNotFoundError:
            self.error = f"warm-start model {self.path} not found"
        except (ValueError, KeyError, OSError) as exc:
            self.error = f"warm-start model {self.path} unusable: {exc}"

    def guess(self, ps: PhaseSetup, ops: ChebOps) -> tuple[Guess | None, str]:
        if self.model is None:
            return None, self.error
        x = fault_features(ps)
        ok, why = self.model.in_range(x)
        if not ok:
            return None, why
        t2, t3 = self.model.predict(x)
        if not (math.isfinite(t2) and math.isfinite(t3)):
            return None, "network output not finite"
        from ..mcpi.picard import PicardDivergence

        try:
            base = cold_guess(ps, ops)  # the network gives times only: cold controls under them
        except PicardDivergence as exc:
            return None, f"cold controls for the network's times did not propagate: {exc}"
        return _times_guess(ps, base, float(t2), float(t3)), ""


def make_guess(warm_start, ps: PhaseSetup, ops: ChebOps) -> tuple[Guess | None, dict]:
    """The warm start's guess, or None (the solver's cold start) with the reason logged.
    Returns (guess, info)."""
    if warm_start is None:
        return None, {"method": "cold", "used": False, "reason": "no warm start asked"}
    g, why = warm_start.guess(ps, ops)
    if g is None:
        log.warning("warm start '%s' not used, falling back to the cold start: %s", warm_start.name, why)
        return None, {"method": warm_start.name, "used": False, "reason": why}
    return g, {"method": warm_start.name, "used": True, "reason": ""}


WARM_STARTS = ("neighbour", "network", "none")
# The warm start onboard: the replanner node's ``warm_start`` parameter by default, the Monte
# Carlo's replanner, and what ``solve --warm-start onboard`` selects.
ONBOARD_WARM_START = "neighbour"


def make_warm_start(name: str, model: str | Path | None = None, neighbours: str | Path | None = None):
    """'neighbour' | 'network' | 'none' (also 'cold', '') -> a warm start object, or None for cold.

    ``model`` and ``neighbours`` override the shipped files. The one constructor the CLI, the
    solver child process and the studies use.
    """
    if name == "network":
        return NetworkWarmStart(model or DEFAULT_MODEL)
    if name == "neighbour":
        return NeighbourWarmStart(neighbours or DEFAULT_NEIGHBOURS)
    if name in ("none", "cold", ""):
        return None
    raise ValueError(f"unknown warm start {name!r} (neighbour, network or none)")
