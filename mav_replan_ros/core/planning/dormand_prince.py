"""The Dormand-Prince 5(4) pair on plain Python numbers: the verification's integrator.

The same method, step-size control and initial step as scipy's ``RK45`` (Dormand & Prince 1980,
J. Comput. Appl. Math. 6, 19; the step control of Hairer, Norsett & Wanner, Solving ODEs I,
Sec. II.4: error in the RMS norm of err / (atol + rtol max(|y|, |y_new|)), safety 0.9, factors in
[0.2, 10], exponent -1/5, no growth right after a rejected step), written for a state of seven
numbers. scipy's stepper works on numpy arrays of 7 numbers, where each call's overhead is most
of its cost; here a step is a few list comprehensions, and the right-hand side returns a tuple
(:func:`..model.dynamics.state_derivative_floats`). Measured on paper cases 1-4, five
verifications each: 4.4 / 3.6 / 3.7 / 4.0 ms with scipy's stepper, 2.8 / 2.2 / 2.3 / 2.6 ms.
It takes the same steps as scipy's RK45 up to rounding (``test_reintegration.py``), so the
tolerance chosen by ``benchmarks/verification_tolerance.py`` holds for it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence

import numpy as np

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 5.0  # the embedded error estimate is of order 4

# Butcher tableau (Dormand & Prince 1980, Table 2), the fifth-order weights B and the error weights E
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1, E3, E4, E5, E6, E7 = -71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40

Rhs = Callable[[float, list[float]], Sequence[float]]


def _rms(values: list[float]) -> float:
    return math.sqrt(sum([v * v for v in values]) / len(values))


class DormandPrince45:
    """A stepper with the interface :func:`.reintegration.fly` uses of scipy's: ``t``, ``y``,
    ``status`` ("running", "finished", "failed"), ``nfev`` and :meth:`step`.

    ``fun(t, y)`` takes and returns plain numbers (a list in, any sequence out).
    """

    floats = True  # the right-hand side works on plain numbers (reintegration picks it by this)

    def __init__(
        self, fun: Rhs, t0: float, y0: Sequence[float], t_bound: float, rtol: float, atol: float | Sequence[float]
    ):
        self.fun, self.t, self.t_bound = fun, float(t0), float(t_bound)
        self._y = [float(v) for v in y0]
        self.rtol = max(float(rtol), 100.0 * sys.float_info.epsilon)  # scipy's floor on rtol
        self.atol = [float(atol)] * len(self._y) if isinstance(atol, (int, float)) else [float(a) for a in atol]
        if len(self.atol) != len(self._y) or min(self.atol) < 0.0:
            raise ValueError(
                f"atol must be a non-negative number or one per state component ({len(self._y)}), not {atol!r}"
            )
        self.direction = 1.0 if self.t_bound >= self.t else -1.0
        self.status = "running"
        self.nfev = 0
        self.f = self._call(self.t, self._y)
        self.h_abs = self._initial_step()

    @property
    def y(self) -> np.ndarray:
        return np.array(self._y)

    def _call(self, t: float, y: list[float]) -> Sequence[float]:
        self.nfev += 1
        return self.fun(t, y)

    def _initial_step(self) -> float:
        """scipy's ``select_initial_step`` (Hairer et al., Sec. II.4) for order 4."""
        t0, y0, f0 = self.t, self._y, self.f
        span = abs(self.t_bound - t0)
        if span == 0.0:
            return 0.0
        scale = [a + abs(y) * self.rtol for a, y in zip(self.atol, y0)]
        d0 = _rms([y / s for y, s in zip(y0, scale)])
        d1 = _rms([f / s for f, s in zip(f0, scale)])
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, span)
        f1 = self._call(t0 + h0 * self.direction, [y + h0 * self.direction * f for y, f in zip(y0, f0)])
        d2 = _rms([(b - a) / s for a, b, s in zip(f0, f1, scale)]) / h0
        h1 = max(1e-6, h0 * 1e-3) if d1 <= 1e-15 and d2 <= 1e-15 else (0.01 / max(d1, d2)) ** (1.0 / 5.0)
        return min(100.0 * h0, h1, span)

    def _attempt(
        self, t: float, y: list[float], k1: Sequence[float], h: float
    ) -> tuple[list[float], Sequence[float], float]:
        """One Dormand-Prince step of size h: (y_new, f(t + h, y_new), the error's RMS norm)."""
        f = self._call
        k2 = f(t + C2 * h, [a + h * A21 * p for a, p in zip(y, k1)])
        k3 = f(t + C3 * h, [a + h * (A31 * p + A32 * q) for a, p, q in zip(y, k1, k2)])
        k4 = f(t + C4 * h, [a + h * (A41 * p + A42 * q + A43 * r) for a, p, q, r in zip(y, k1, k2, k3)])
        k5 = f(
            t + C5 * h, [a + h * (A51 * p + A52 * q + A53 * r + A54 * s) for a, p, q, r, s in zip(y, k1, k2, k3, k4)]
        )
        k6 = f(
            t + h,
            [
                a + h * (A61 * p + A62 * q + A63 * r + A64 * s + A65 * w)
                for a, p, q, r, s, w in zip(y, k1, k2, k3, k4, k5)
            ],
        )
        y_new = [
            a + h * (B1 * p + B3 * r + B4 * s + B5 * w + B6 * x) for a, p, r, s, w, x in zip(y, k1, k3, k4, k5, k6)
        ]
        k7 = f(t + h, y_new)
        rtol = self.rtol
        err = [
            h * (E1 * p + E3 * r + E4 * s + E5 * w + E6 * x + E7 * z) / (tol + max(abs(a), abs(b)) * rtol)
            for p, r, s, w, x, z, a, b, tol in zip(k1, k3, k4, k5, k6, k7, y, y_new, self.atol)
        ]
        return y_new, k7, _rms(err)

    def step(self) -> str | None:
        """Advance one accepted step (or to ``t_bound``); a message when the step size underflows."""
        if self.status != "running":
            raise RuntimeError("step on a finished or failed integration")
        t, y = self.t, self._y
        if t == self.t_bound:
            self.status = "finished"
            return None
        min_step = 10.0 * abs(math.nextafter(t, self.direction * math.inf) - t)
        h_abs = max(self.h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                self.status = "failed"
                return "Required step size is less than spacing between numbers."
            t_new = t + h_abs * self.direction
            if self.direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)
            y_new, f_new, error = self._attempt(t, y, self.f, h)
            if error < 1.0:
                factor = MAX_FACTOR if error == 0.0 else min(MAX_FACTOR, SAFETY * error**ERROR_EXPONENT)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT)
            rejected = True
        self.t, self._y, self.f, self.h_abs = t_new, y_new, f_new, h_abs
        if self.direction * (self.t - self.t_bound) >= 0:
            self.status = "finished"
        return None
