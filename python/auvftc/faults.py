"""Thruster fault models as data (Eq. 4: tau = B (I - K(t)) u, k_ii in [0, 1]).

Python builds them; the Rust core evaluates them every control step and logs K(t) in every
result (``result.K``), which is what the plots show.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict

from . import _core


class FaultProfile:
    """Base of the fault profiles of one thruster."""

    KIND = ""

    def to_dict(self) -> Dict[str, Any]:
        d: Dict[str, Any] = {"kind": self.KIND}
        d.update({k: float(v) for k, v in self.__dict__.items()})
        return d




@dataclass(frozen=True)
class NoFault(FaultProfile):
    """A healthy thruster."""

    KIND = "none"



@dataclass(frozen=True)
class Eq26(FaultProfile):
    """Eq. 26 (ramp + sine), continuous at onset + 30 s:
    0.29/30 (t - t0) + 0.01 sin(pi/5 (t - t0)) for t0 <= t < t0 + 30,
    0.29 + 0.01 sin(pi/10 (t - t0 - 30)) after."""

    KIND = "eq26"
    onset: float = 20.0



@dataclass(frozen=True)
class Eq27(FaultProfile):
    """Eq. 27 (exponential): final (1 - exp(-(t - t0)/tau)) from the onset t0."""

    KIND = "eq27"
    onset: float = 20.0
    final: float = 0.5
    tau: float = 10.0



@dataclass(frozen=True)
class TotalFailure(FaultProfile):
    """The thruster delivers nothing from `onset` (k = 1)."""

    KIND = "total"
    onset: float = 0.0



@dataclass(frozen=True)
class ConstantLoss(FaultProfile):
    """A constant loss of effectiveness `k` from `onset`."""

    KIND = "constant"
    onset: float = 0.0
    k_loss: float = 0.5

    def to_dict(self) -> Dict[str, Any]:
        return {"kind": self.KIND, "onset": float(self.onset), "k": float(self.k_loss)}



@dataclass(frozen=True)
class Intermittent(FaultProfile):
    """Loss `k` during the first `duty` fraction of every `period` seconds from `onset`."""

    KIND = "intermittent"
    onset: float = 0.0
    period: float = 10.0
    duty: float = 0.5
    k_loss: float = 1.0

    def to_dict(self) -> Dict[str, Any]:
        return {"kind": self.KIND, "onset": float(self.onset), "period": float(self.period),
                "duty": float(self.duty), "k": float(self.k_loss)}



@dataclass(frozen=True)
class Stuck(FaultProfile):
    """From `onset` the thruster delivers `value` (N) whatever it is commanded."""

    KIND = "stuck"
    onset: float = 0.0
    value: float = 0.0




_KINDS = {c.KIND: c for c in (NoFault, Eq26, Eq27, TotalFailure, ConstantLoss, Intermittent, Stuck)}


def fault_from_dict(d: Dict[str, Any]) -> FaultProfile:
    """A profile from its dict form ({"kind": ..., parameters})."""
    d = dict(d)
    kind = d.pop("kind", None)
    if kind not in _KINDS:
        raise _core.ScenarioError(
            f"could not read scenario: fault kind {kind!r}: expected one of {sorted(_KINDS)}")
    cls = _KINDS[kind]
    if "k" in d and cls in (ConstantLoss, Intermittent):
        d["k_loss"] = d.pop("k")
    try:
        return cls(**{k: float(v) for k, v in d.items()})
    except TypeError as e:
        raise _core.ScenarioError(f"could not read scenario: fault {kind!r}: {e}") from None


__all__ = ["ConstantLoss", "Eq26", "Eq27", "FaultProfile", "Intermittent", "NoFault", "Stuck",
           "TotalFailure", "fault_from_dict"]
