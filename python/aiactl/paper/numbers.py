"""The paper's numbers and settings, stated once: its title, Table 3, the overshoot reductions it
claims, and the settings the reproduction runs it in.

Tables 1 and 2 of the paper sit beside the set-ups they belong to, in the
experiment files (``[controllers.paper]`` of ``experiments/paper/*.toml``);
everything else the reproduction compares with is here.  Keys are lower case
(``ts`` s, ``os`` %, ``ess`` mm), as in the reproduction's tables.
"""

from __future__ import annotations

__all__ = ["PAPER_TITLE", "PAPER_TABLE3", "PAPER_OS_REDUCTION", "TABLE3_LABELS", "SETTINGS", "PHYSICS_TUNED",
           "DRIFT", "EXTRA_SETTINGS", "ALL_SETTINGS"]

#: Settings of the paper reproduction (the ``setting`` of an experiment file): the idealised loop,
#: the IPA's hardware, the nonlinear physics plant, the physics plant identified the paper's way.
SETTINGS: tuple[str, ...] = ("paper", "hardware", "physics", "identified")
#: The realistic setting: every controller tuned by the same robust PSO on the physics plant
#: (committed under experiments/physics-tuned/, evaluated on held-out scenarios).
PHYSICS_TUNED = "physics-tuned"
#: What the paper does not test: each adaptive controller holding a setpoint for ten minutes under
#: encoder noise, without and with each safeguard (experiments/sweeps/drift*.toml).
DRIFT = "drift"
#: The settings that are not experiment files: they run beside at least one that is.
EXTRA_SETTINGS: tuple[str, ...] = (PHYSICS_TUNED, DRIFT)
#: Every setting ``aiactl reproduce --settings`` accepts.
ALL_SETTINGS: tuple[str, ...] = SETTINGS + EXTRA_SETTINGS

#: Title of the reproduced paper.
PAPER_TITLE = "Development of Nonlinear Adaptive PI Controller For Improved Pneumatic Actuator System"

#: Table 3 of the paper (PSO comparison): label -> settling time ``ts`` (s), overshoot ``os`` (%),
#: steady-state error ``ess`` (mm).
PAPER_TABLE3: dict[str, dict[str, float]] = {
    "NonL AIA": {"ts": 0.015, "os": 0.28, "ess": 0.00647},
    "PSO AIA": {"ts": 0.3, "os": 0.5, "ess": 0.01433},
    "PSO PID": {"ts": 1.5, "os": 12.0, "ess": 0.000151},
    "PSO PI": {"ts": 1.0, "os": 20.0, "ess": 0.00023},
}

#: The abstract's and conclusion's overshoot reductions by the NonL AIA (points):
#: differences of Table 3's overshoots (20 - 0.28, 12 - 0.28, 0.5 - 0.28).
PAPER_OS_REDUCTION: dict[str, float] = {"PSO PI": 19.72, "PSO PID": 11.72, "PSO AIA": 0.22}

#: The three PSO-tuned controllers of Table 3, in the paper's order of the claims.
TABLE3_LABELS: tuple[str, ...] = ("PSO PI", "PSO PID", "PSO AIA")
