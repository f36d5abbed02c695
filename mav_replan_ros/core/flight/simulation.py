"""The vehicle as the simulator flies it: 3-DOF dynamics (eq. 2-5), stage logic, plan following.

Pure numpy (the ROS simulator node is a thin adapter). Integration is RK4 with a fixed step of
its own (not the solver's MCPI), with the *physical* density model. This is the truth model: it
flies a :class:`~.dispersions.Dispersion` (density scale and altitude perturbation, each
stage's thrust and Isp, lift-off mass and stage-1 propellant load) and an optional drag scale,
and a :class:`~.faults.FaultProfile` sets the thrust fraction of the stage it names.

The vehicle flies the active plan: the thrust direction is the plan's interpolant at the current
time (held at its last value past the phase's end); stage 1 burns until its propellant is gone
(at the fraction in force, whatever the plan assumed), coasts until the plan's coast end, drops
stage 1 (dry mass plus any propellant left) and burns stage 2 until the cut-off or its
propellant is gone. The cut-off is the plan's orbit-burn end, or, when the plan sets
``cutoff_energy``, the moment the specific orbital energy reaches it (the guidance's rule: a
dispersed thrust or Isp changes the burn time, the energy needed does not). A plan that starts
in the future (see the replanner's look-ahead) takes over when its start time comes; until then
the previous plan is flown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..config.params import Config
from ..model.dynamics import Model, accel_one
from ..model.orbit import OrbitState, orbit_state, specific_energy
from ..model.propulsion import mass_flow
from ..planning.burn_phase import BurnPhase
from ..planning.nominal_file import launch_state, load_nominal_phases
from .dispersions import Dispersion
from .faults import FaultProfile

# The energy cut-off ends the burn within this of the commanded energy [J/kg] (~0.06 m of
# semi-major axis at 300 km: da = 2 a^2 dE / mu).
CUTOFF_TOL = 0.1


@dataclass
class ActivePlan:
    """A plan as flown: its phases (those still to fly) and, if set, the energy cut-off [J/kg]."""

    plan_id: int
    phases: list[BurnPhase]
    cutoff_energy: float | None = None  # specific orbital energy v^2/2 - mu/r that ends the orbit burn

    @property
    def start(self) -> float:
        return self.phases[0].t0

    def phase(self, name: str) -> BurnPhase:
        found = self.find(name)
        if found is None:
            raise KeyError(f"plan {self.plan_id} has no {name} phase")
        return found

    def find(self, name: str) -> BurnPhase | None:
        return next((p for p in self.phases if p.name == name), None)

    @property
    def coast_end(self) -> float:
        """When stage 1 separates: the coast's end, or the orbit burn's start in a plan without a coast."""
        coast = self.find("coast")
        return coast.tf if coast is not None else self.phase("orbit").t0


@dataclass
class VehicleSim:
    """Truth model of one flight. Times in s since launch, SI state, MCI frame."""

    cfg: Config
    r: np.ndarray
    v: np.ndarray
    m: float
    t: float = 0.0
    drag_scale: float = 1.0
    stage: int = 1
    phase: str = "ascent"  # ascent | coast | orbit | done | impact
    prop1: float = 0.0  # stage-1 propellant left [kg]
    prop2: float = 0.0
    upper_dry: float = 0.0  # mass after separation less stage-2 propellant [kg]
    dispersion: Dispersion = field(default_factory=Dispersion.none)
    fault: FaultProfile | None = None  # the thrust fraction of the stage it names
    pending_fault: tuple[float, float] | None = None  # (at_time, eta): an injected step not yet in force
    plan: ActivePlan | None = None
    model: Model | None = None
    queued: list[ActivePlan] = field(default_factory=list)
    thrust: float = 0.0
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    _last_direction: tuple[BurnPhase, float, np.ndarray] | None = field(default=None, repr=False)  # see _direction_now

    @classmethod
    def at_launch(
        cls,
        cfg: Config,
        plan: ActivePlan | None = None,
        dispersion: Dispersion | None = None,
        fault: FaultProfile | None = None,
        drag_scale: float = 1.0,
    ) -> VehicleSim:
        """On the pad, flying ``plan`` (default: the nominal ascent, plan 0) with the truth model
        ``dispersion`` (default: ``Dispersion.none()``), the fault ``fault`` and the drag times
        ``drag_scale``."""
        x0 = launch_state(cfg)
        if plan is None:
            plan = ActivePlan(0, load_nominal_phases(cfg.mars.g0))
        if dispersion is None:
            dispersion = Dispersion.none()
        s1, s2 = cfg.vehicle.stage1, cfg.vehicle.stage2
        prop1, prop2 = s1.propellant * dispersion.prop1_scale, s2.propellant * dispersion.prop2_scale
        m0 = x0.m + dispersion.liftoff_mass_delta_kg + (prop1 - s1.propellant) + (prop2 - s2.propellant)
        upper_dry = s2.dry_mass + cfg.vehicle.payload  # the lift-off mass error is stage 1's: dropped at separation
        # the physical (discontinuous) density model, not the solver's tapered one
        return cls(
            cfg,
            x0.r.copy(),
            x0.v,
            m0,
            0.0,
            drag_scale,
            prop1=prop1,
            prop2=prop2,
            upper_dry=upper_dry,
            dispersion=dispersion,
            fault=fault,
            plan=plan,
            model=Model.from_mars(cfg.mars),
        )

    # -- commands
    def inject_fault(self, eta: float, at_time: float | None = None) -> None:
        """A stage-1 step to ``eta`` at ``at_time`` (now if None or < 0). It takes force only while
        stage 1 burns, and then replaces the fault profile from that time on."""
        self.pending_fault = (self.t if at_time is None or at_time < 0 else at_time, float(eta))

    def set_plan(self, plan: ActivePlan) -> None:
        """Take a new plan now (if it starts now or earlier) or when its start time comes."""
        if plan.start <= self.t + 1e-9:
            self.plan = plan
        else:
            self.queued = [q for q in self.queued if q.plan_id < plan.plan_id] + [plan]

    # -- physics
    def fraction(self, stage: int, t: float) -> float:
        """Thrust fraction of ``stage``'s engine at time t: its fault profile's, else 1."""
        f = self.fault
        return f.eta_at(t) if f is not None and f.stage == stage else 1.0

    @property
    def eta(self) -> float:
        """Stage-1 thrust fraction in force now."""
        return self.fraction(1, self.t)

    @property
    def eta2(self) -> float:
        """Stage-2 thrust fraction in force now."""
        return self.fraction(2, self.t)

    def burn(self, at: float | None = None) -> tuple[float, float, np.ndarray]:
        """(thrust N, mass flow kg/s, unit direction) in the current phase: the direction now, the
        thrust fraction at time ``at`` (default now; a step flies its midpoint's)."""
        cfg, disp = self.cfg, self.dispersion
        te = self.t if at is None else at
        if self.phase == "ascent" and self.prop1 > 0.0:
            T = self.fraction(1, te) * disp.thrust(cfg, 1)
            return T, mass_flow(T, disp.isp(cfg, 1), cfg.mars.g0), self._direction_now()
        if self.phase == "orbit" and self.prop2 > 0.0 and self.plan is not None:
            T = self.fraction(2, te) * disp.thrust(cfg, 2)
            return T, mass_flow(T, disp.isp(cfg, 2), cfg.mars.g0), self._direction_now()
        return 0.0, 0.0, np.zeros(3)

    def _steering(self) -> BurnPhase | None:
        """The plan phase that steers the current burn, None when none does (the ascent without
        a plan flies radially; the orbit burn needs a plan)."""
        if self.plan is None:
            return None
        ph = self.plan.find(self.phase) if self.phase == "ascent" else self.plan.phase("orbit")
        return ph if ph is not None and ph.u is not None else None

    def _directions(self, times: np.ndarray) -> np.ndarray:
        """Thrust directions of the current burn at ``times`` [k, 3]: the plan's interpolant, or
        radial at the current position. The last row is kept for the direction at that time."""
        ph = self._steering()
        if ph is None:
            return np.tile(self.r / np.linalg.norm(self.r), (len(times), 1))
        d = ph.direction(times)
        self._last_direction = (ph, float(times[-1]), d[-1])
        return d

    def _direction_now(self) -> np.ndarray:
        """The direction at the current time (the interpolant's last evaluation when it was at
        this time and by this phase: a step ends where its last stage was evaluated)."""
        ph, cached = self._steering(), self._last_direction
        if ph is not None and cached is not None and cached[0] is ph and cached[1] == self.t:
            return cached[2]
        return self._directions(np.array([self.t]))[0]

    def _truth(self) -> Model:
        if self.model is None:
            self.model = Model.from_mars(self.cfg.mars)
        return self.model

    def _deriv(self, r, v, m, T, d):
        mod = self._truth()
        k = self.drag_scale * self.dispersion.density_factor(math.hypot(*r) - mod.radius)
        return v, accel_one(mod, r, v, d, m, T, density_scale=k)

    def specific_force(self) -> np.ndarray:
        """What an accelerometer measures: total non-gravitational acceleration (MCI) [m/s^2]."""
        T, _, d = self.burn()
        _, a = self._deriv(self.r, self.v, self.m, T, d)
        return a - _gravity(self._truth(), self.r)

    @property
    def energy(self) -> float:
        """Specific orbital energy v^2/2 - mu/|r| [J/kg]."""
        return specific_energy(self.cfg.mars.mu, self.r, self.v)

    def _cut_off(self) -> bool:
        """The orbit burn is over: the plan's cut-off energy reached, or (none set) its end time."""
        assert self.plan is not None
        if self.plan.cutoff_energy is not None:
            return self.energy >= self.plan.cutoff_energy - CUTOFF_TOL
        return self.t >= self.plan.phase("orbit").tf - 1e-9

    def _events(self) -> None:
        if self.pending_fault is not None and self.t >= self.pending_fault[0] - 1e-9:
            if self.phase == "ascent" and self.prop1 > 0.0:
                self.fault = FaultProfile.step(self.t, self.pending_fault[1])
            self.pending_fault = None
        while self.queued and self.queued[0].start <= self.t + 1e-9:
            self.plan = self.queued.pop(0)
        if self.phase == "ascent" and self.prop1 <= 1e-9:
            self.phase = "coast"
        if self.phase == "coast" and self.plan is not None and self.t >= self.plan.coast_end - 1e-9:
            # separation: stage 1 goes, with whatever propellant it still holds (eq. 6 when empty)
            self.m = self.upper_dry + self.prop2
            self.stage, self.phase = 2, "orbit"
        if self.phase == "orbit" and (self.prop2 <= 1e-9 or self.plan is None or self._cut_off()):
            self.phase = "done"
        if np.linalg.norm(self.r) < self.cfg.mars.radius and self.t > 1.0:
            self.phase = "impact"

    def _step_limit(self, dt: float) -> float:
        """dt shortened to land on the next coast end / orbit-burn end / plan start / fault corner."""
        h = dt
        if self.plan is not None and self.phase == "coast":
            end = self.plan.coast_end
            if end > self.t:
                h = min(h, end - self.t)
        if self.plan is not None and self.phase == "orbit" and self.plan.cutoff_energy is None:
            end = self.plan.phase("orbit").tf
            if end > self.t:
                h = min(h, end - self.t)
        for q in self.queued[:1]:
            if q.start > self.t:
                h = min(h, q.start - self.t)
        if self.pending_fault is not None and self.pending_fault[0] > self.t:
            h = min(h, self.pending_fault[0] - self.t)
        for c in self.fault.corners if self.fault is not None else ():
            if c > self.t + 1e-9:
                h = min(h, c - self.t)
        return h

    def _energy_limit(self, h: float, T: float, d: np.ndarray) -> float:
        """h shortened to land on the cut-off energy, from below: the energy's rate is the thrust
        power per unit mass (gravity conserves it, drag is nil at the orbit burn) and grows over
        a step as mass burns (~1 % over 2 s), so the step aims 10 % short until the gap is within
        100 tolerances, then at the gap (there the rate's growth is far below the tolerance)."""
        if self.phase != "orbit" or self.plan is None or self.plan.cutoff_energy is None or T <= 0.0:
            return h
        rate = T / self.m * float(d @ self.v)
        if rate <= 0.0:
            return h
        gap = self.plan.cutoff_energy - self.energy
        return min(h, (gap if gap <= 100.0 * CUTOFF_TOL else 0.9 * gap) / rate)

    def step(self, dt: float) -> None:
        """Advance by dt (s) with RK4, shortening the step to land on phase events."""
        self._events()
        if self.phase in ("done", "impact"):
            return
        h = self._step_limit(dt)
        T, mdot, d = self.burn(self.t + 0.5 * h)
        # land exactly on burn-out and on the energy cut-off too
        if mdot > 0.0:
            prop = self.prop1 if self.phase == "ascent" else self.prop2
            h = min(h, prop / mdot)
        h = max(self._energy_limit(h, T, d), 1e-9)
        r, v, m, t = self.r, self.v, self.m, self.t
        # the directions at the step's start, midpoint and end, in one interpolation
        d0, dh, d1 = self._directions(np.array([t, t + 0.5 * h, t + h])) if T > 0.0 else (d, d, d)
        k1r, k1v = self._deriv(r, v, m, T, d0)
        k2r, k2v = self._deriv(r + 0.5 * h * k1r, v + 0.5 * h * k1v, m - 0.5 * h * mdot, T, dh)
        k3r, k3v = self._deriv(r + 0.5 * h * k2r, v + 0.5 * h * k2v, m - 0.5 * h * mdot, T, dh)
        k4r, k4v = self._deriv(r + h * k3r, v + h * k3v, m - h * mdot, T, d1)
        self.r = r + h / 6.0 * (k1r + 2 * k2r + 2 * k3r + k4r)
        self.v = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        self.m = m - h * mdot
        if self.phase == "ascent":
            self.prop1 = max(0.0, self.prop1 - h * mdot)
        elif self.phase == "orbit":
            self.prop2 = max(0.0, self.prop2 - h * mdot)
        self.t += h
        self._events()
        # what is commanded now (the state reports the direction at its own time, not the step's start)
        self.thrust, _, self.direction = self.burn()

    @property
    def altitude(self) -> float:
        """Height above the reference sphere [m]."""
        return float(np.linalg.norm(self.r) - self.cfg.mars.radius)

    def orbit(self) -> OrbitState:
        return orbit_state(self.cfg, self.r, self.v)


def _gravity(model: Model, r: np.ndarray) -> np.ndarray:
    """-mu r / |r|^3 for one position (the gravity term of eq. 4)."""
    return -model.mu * r / np.linalg.norm(r) ** 3
