"""The orbit decision: when a verified replan moves it, down or up (the guidance cycle's rule).

- A replan worse than the decided type revises it at once when it answers a new fault estimate
  (the plan in force was made for a thrust no longer there). A worse *periodic* replan is not
  flown but held as a candidate, confirmed by the next replan (due at once): when that one is
  worse too, the decision moves to the better of the two and the later plan is flown; when it is
  not, the candidate is dropped.
- A replan better than the decided type is flown (its orbit also meets the decided type's rule);
  when the next flown replan is better too, the decision moves up to the worse of the two, once
  per flight. A decision moved down in the stage-1 burn, on states whose drag and thrust the model
  does not know yet, otherwise stays there while every later plan reaches the better type.
- Against flip-flopping: every change needs two replans in a row that agree (but a fault
  estimate's downgrade), and a decision moves up at most once, so it turns back at most once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..config.params import Config
from ..planning.plan import Plan
from .decision_rules import orbit_text, upgrade_type
from .replanner import RANK


@dataclass(frozen=True)
class Verdict:
    held: bool  # a worse periodic replan, held as a candidate (not flown)
    decisions: tuple[dict, ...]  # the decision changes it made


@dataclass
class DecisionRules:
    cfg: Config
    decided: str = "A"
    decisions: list[dict] = field(default_factory=list)  # {t_s, orbit_type, reason}, every change in order
    held: int = 0  # worse periodic replans held as candidates
    candidate: str | None = None  # the held candidate's type
    better: str | None = None  # the type of the last flown replan, when better than the decided one
    upgraded: bool = False  # the decision has moved up once

    def __post_init__(self):
        self.decide(0.0, self.decided, "nominal ascent")

    def decide(self, t: float, orbit_type: str, reason: str) -> dict:
        d = {"t_s": float(t), "orbit_type": orbit_type, "reason": reason}
        self.decided = orbit_type
        self.decisions.append(d)
        return d

    def judge(self, t: float, plan: Plan, urgent: bool, eta: float, eta2: float) -> Verdict:
        """A verified replan answered at t: held, or flown with the decision changes it makes."""
        n = len(self.decisions)
        new = plan.orbit_type
        if RANK[new] > RANK[self.decided]:
            if not urgent and self.candidate is None:
                self.candidate = new
                self.better = None  # a worse replan between two better ones: not two in a row
                self.held += 1
                return Verdict(True, ())
            if urgent:
                self.decide(
                    t,
                    new,
                    f"replan on a new fault estimate (eta {eta:.3f}, eta2 {eta2:.3f}) reaches {new}: "
                    f"{orbit_text(plan)}",
                )
            else:
                to = min(self.candidate or new, new, key=RANK.__getitem__)
                self.decide(t, to, f"two replans in a row reach {self.candidate} then {new}: {orbit_text(plan)}")
        up = upgrade_type(self.cfg, plan)
        self.better = self._better_after(t, up, plan) if RANK[up] < RANK[self.decided] else None
        self.candidate = None
        return Verdict(False, tuple(self.decisions[n:]))

    def _better_after(self, t: float, new: str, plan: Plan) -> str | None:
        """A flown replan better than the decided type (``new``: its upgrade type): the decision
        moves up to the worse of it and the last flown replan when that one was better too, once
        per flight; returns what the next replan compares with (None after a move up)."""
        if self.better is None or self.upgraded:
            return new
        to = max(self.better, new, key=RANK.__getitem__)
        self.upgraded = True
        self.decide(
            t,
            to,
            f"two replans in a row reach {self.better} then {new}, better than {self.decided}: {orbit_text(plan)}",
        )
        return None
