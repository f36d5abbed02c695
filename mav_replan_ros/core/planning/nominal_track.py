"""The nominal stage-1 ascent on a time grid: how far a fault state is from it.

A warm-start table solved on dispersed fault states (``dataset --state-dispersion``) knows each
entry's deviation from the nominal at its t_fail. A query needs the same deviation for its own
state, at any time of the stage-1 burn, in microseconds: the nominal is tabulated once
(:func:`.nominal.nominal_track`, at ``train`` time, stored in the table) and interpolated
linearly (0.5 s steps: under 1 m and 0.02 m/s of interpolation error, against 300 m and 3 m/s
of dispersion).

A replan from a state flown on after the fault (the closed loop's look-ahead) is compared with
the nominal flown on with the fault's thrust: to first order in the time since the fault, the
lost thrust (1 - eta) T1 along the nominal direction takes (1 - eta) a_T dt from the velocity
and half that times dt from the position, and the lower mass flow leaves (1 - eta) mdot dt of
propellant on board. The deviation found is referred back to t_fail (to first order: the
position less the velocity deviation times dt), where the table's entries hold theirs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scp.problem import FaultState

GRID_STEP_S = 0.5


@dataclass(frozen=True)
class NominalTrack:
    """The nominal ascent at grid times ``t`` [K] s: state ``x`` [K, 7] (r m, v m/s, m kg) and
    the stage-1 thrust acceleration at eta = 1, ``a_thrust`` [K, 3] m/s^2; ``mdot`` its mass
    flow [kg/s]."""

    t: np.ndarray
    x: np.ndarray
    a_thrust: np.ndarray
    mdot: float

    def _at(self, values: np.ndarray, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, values[:, k]) for k in range(values.shape[1])])

    def deviation(self, fault: FaultState) -> np.ndarray | None:
        """[r, v, m] of ``fault`` less the nominal flown to ``fault.t`` with stage 1 at ``fault.eta``
        since ``fault.t_fail``, referred back to t_fail (the table's entries hold their deviation
        at t_fail: a velocity deviation dv has moved the position by dv dt since), [7] SI. None
        outside the tabulated ascent, i.e. after the nominal burn-out (a degraded stage 1 burns
        longer; such a replan takes the (t_fail, eta) fit)."""
        if not (self.t[0] <= fault.t_fail <= fault.t <= self.t[-1]):
            return None
        dt = fault.t - fault.t_fail
        lost = 1.0 - fault.eta
        ref = self._at(self.x, fault.t)
        a = self._at(self.a_thrust, 0.5 * (fault.t + fault.t_fail))
        ref[3:6] -= lost * a * dt
        ref[0:3] -= 0.5 * lost * a * dt * dt
        ref[6] += lost * self.mdot * dt
        dev = np.concatenate([fault.r, fault.v, [fault.m]]) - ref
        dev[0:3] -= dev[3:6] * dt
        return dev

    def arrays(self) -> dict[str, np.ndarray]:
        """The track as named arrays (stored in the warm-start table's ``.npz``)."""
        return {
            "nominal_t_s": self.t,
            "nominal_x": self.x,
            "nominal_a_thrust": self.a_thrust,
            "nominal_mdot": np.array(self.mdot),
        }

    @classmethod
    def from_arrays(cls, z) -> NominalTrack:
        return cls(
            np.asarray(z["nominal_t_s"], float),
            np.asarray(z["nominal_x"], float),
            np.asarray(z["nominal_a_thrust"], float),
            float(z["nominal_mdot"]),
        )
