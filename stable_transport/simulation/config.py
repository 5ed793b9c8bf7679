"""Engine and protocol numbers of the physics check, units, and the limits on the work.

Ratios refer to the *assembly size* (the diameter of the parts' vertex set). Engine units are
SI: lengths convert from ``units['length']`` (mm, cm, m) and masses from ``units['mass']`` (g,
kg); other units (the paper's abstract "units") are relative scales (:func:`engine_scales`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Assembly
from ..scenario import METRES_PER_UNIT as LENGTH_UNITS

MASS_UNITS = {"g": 1e-3, "kg": 1.0}
"""Kilograms per scenario mass unit."""
GRAVITY_SI = 9.81
"""Gravity in the engine (m/s^2); a quasi-static outcome does not depend on it."""
ABSTRACT_SIZE_M = 0.2
"""Engine size (m) of an assembly whose length unit is not m, cm or mm (e.g. ``units``)."""

FLOORS = ("coulomb", "contact")
"""Support models: ``coulomb`` (default): planar parts, support friction computed from each
part's velocity field over a pressure distribution (support.py); ``contact``: the former model,
a foot body resting on a MuJoCo floor (soft contact; creeps near the friction-cone edge)."""
SUPPORTS = ("uniform", "dipod", "tripod", "random")
"""Pressure distributions of the ``coulomb`` floor (support.py)."""
SUPPORT_ON = ("part", "model")
"""Where the pressure distribution lies: under the part (or its ``support_area``), or on the
area the part's support model certifies (the disk of radius r for ``paper``), support.py."""
ENGINES = ("mujoco", "dart")

MAX_SIM_TIME = 600.0
"""Longest push simulated (s of simulated time, settling excluded): 300 000 steps at 2 ms,
about a minute of CPU for a two-part assembly (measured: 0.2 ms per step). Longer requests
are refused, not truncated."""
MAX_STEPS = 1_000_000
"""Most engine steps of one run (a smaller time step shortens MAX_SIM_TIME accordingly)."""


@dataclass(frozen=True)
class SimConfig:
    """Engine and protocol numbers; ratios are relative to the assembly size (its diameter)."""

    timestep: float = 2e-3
    """Engine time step (s)."""
    timeconst: float = 4e-3
    """Contact ``solref`` time constant (s), kept >= 2 time steps; damping ratio 1."""
    dampratio: float = 1.0
    """Contact ``solref`` damping ratio."""
    solimp: tuple[float, float, float] = (0.5, 0.999, 1e-4)
    """Contact ``solimp`` (dmin, dmax, width in metres). A soft onset (dmin 0.5) keeps a sliding
    fence contact from fluttering (with dmin 0.99 a block slid 18 % faster than Coulomb's
    rate); the narrow width and the 4 ms time constant keep penetration near 30 um."""
    impratio: float = 1000.0
    """Friction / normal impedance ratio: stiff friction, so a sticking contact barely creeps."""
    cone: str = "elliptic"
    """MuJoCo friction cone of the pushing contacts (``elliptic`` or ``pyramidal``)."""
    friction_solref: tuple[float, float] | None = None
    """``solreffriction`` of frictional pairs (None: same as the normal direction)."""
    tolerance: float = 1e-12
    """Constraint solver tolerance (1e-10 lets a contact at the friction-cone edge creep)."""
    iterations: int = 200
    thickness_ratio: float = 0.1
    """Part thickness / assembly size (thin prisms: no tipping)."""
    speed_ratio: float = 0.25
    """Speed of the fastest assembly point, in assembly sizes per second."""
    travel_ratio: float = 2.0
    """Push length: distance travelled by the fastest assembly point, in assembly sizes."""
    settle_time: float = 0.3
    """Time the parts rest against the still pusher before the push (s)."""
    ramp_time: float = 0.2
    """Smooth start (s): the progress rate rises from 0 to 1 as a smoothstep."""
    drift_ratio: float = 0.02
    """Drift threshold: a part may move this fraction of the assembly size in the pusher frame."""
    drift_angle_deg: float = 2.0
    """Drift threshold on a part's orientation in the pusher frame (degrees)."""
    slip_rate_limit: float = 1e-3
    """Verdict threshold on the slip rate: a part whose pose in the pusher frame keeps moving
    faster than this length per length pushed (1e-3 = 1 mm per metre) is *sliding*, whatever
    its drift so far (docs/physics.md, "One verdict")."""
    rate_window: float = 0.5
    """The slip rate is the least-squares slope of the vertex drift against the distance pushed
    over this last fraction of the push (after the start ramp)."""
    stop_factor: float = 3.0
    """Stop early once the drift exceeds this multiple of a threshold (0: never)."""
    record_dt: float = 0.02
    """Sampling period of the recorded poses (s)."""
    pusher_mass_ratio: float = 1e5
    """Pusher mass / total part mass. Its joints are overwritten every step, but within a step
    the contact reaction changes its velocity by F dt / M, and the parts follow: at a ratio of
    1000 that made a block on a fence creep 0.5 mm per metre pushed; 1e5 gives 0.04 (1e7 is
    numerically too stiff)."""
    contact_margin_ratio: float = 0.0
    """Contact margin / size: contacts stay in the solver while surfaces are this close; all
    surfaces act inflated by it, a constant offset removed by measuring drift from the settled
    poses."""
    mu_override: float | None = None
    """Use this part--part and part--pusher friction instead of the scenario's contacts' mu."""
    floor: str = "coulomb"
    """Support model, one of :data:`FLOORS`."""
    support: str = "uniform"
    """Pressure distribution of the ``coulomb`` floor, one of :data:`SUPPORTS`."""
    support_on: str = "part"
    """Area of the pressure distribution, one of :data:`SUPPORT_ON`."""
    support_seed: int = 0
    """Seed of the ``dipod``/``tripod`` orientation and the ``random`` weights."""
    support_grid: int = 6
    """Uniform pressure: about ``support_grid^2`` cells over each part's polygon."""
    regularization_ratio: float = 1e-3
    """Smooth Coulomb support friction: regularisation speed eps = this x the push speed
    (``speed_ratio`` sizes/s). A support point at speed v gets f (v / sqrt(v^2 + eps^2)):
    under 1 % short of Coulomb's magnitude for v > 7 eps."""

    def __post_init__(self):
        if not (self.timestep > 0 and self.timeconst >= 2 * self.timestep):
            raise ValueError("need timestep > 0 and timeconst >= 2 timestep")
        if not (self.speed_ratio > 0 and self.travel_ratio >= 0 and self.settle_time >= 0):
            raise ValueError("need speed_ratio > 0, travel_ratio >= 0, settle_time >= 0")
        if self.floor not in FLOORS:
            raise ValueError(f"floor must be one of {', '.join(FLOORS)}, got {self.floor!r}")
        if self.support not in SUPPORTS:
            raise ValueError(f"support must be one of {', '.join(SUPPORTS)}, "
                             f"got {self.support!r}")
        if self.support_on not in SUPPORT_ON:
            raise ValueError(f"support_on must be one of {', '.join(SUPPORT_ON)}, "
                             f"got {self.support_on!r}")
        if not (self.slip_rate_limit > 0 and 0 < self.rate_window <= 1):
            raise ValueError("need slip_rate_limit > 0 and 0 < rate_window <= 1")
        if not (self.regularization_ratio > 0 and self.support_grid >= 1):
            raise ValueError("need regularization_ratio > 0 and support_grid >= 1")

    @property
    def max_time(self) -> float:
        """Longest push this configuration simulates (s): MAX_SIM_TIME or MAX_STEPS steps."""
        return min(MAX_SIM_TIME, MAX_STEPS * self.timestep)


DEFAULT_CONFIG = SimConfig()
"""The default configuration (``coulomb`` floor, uniform pressure)."""

CONTACT_FLOOR = SimConfig(floor="contact", timeconst=8e-3, solimp=(0.99, 0.999, 5e-4),
                          impratio=100.0,
                          pusher_mass_ratio=1000.0, contact_margin_ratio=0.002,
                          tolerance=1e-10, iterations=100)
"""The former model (issue 5) with its own numbers: parts on a MuJoCo floor (``--floor
contact``). A margin of 0.2 % of the size keeps the sliding foot from hopping off the floor."""

QUICK = SimConfig(settle_time=0.1, ramp_time=0.1, travel_ratio=0.5)
"""A coarse, short configuration for tests (a fraction of a second of wall time per push)."""


def assembly_size(assembly: Assembly) -> float:
    """Diameter of the parts' vertex set (scenario units): the length all ratios refer to."""
    pts = np.vstack([p.polygon for p in assembly.parts])
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    return float(d.max())


def engine_scales(assembly: Assembly, units: dict | None) -> tuple[float, float]:
    """(metres per length unit, kilograms per mass unit) for the engine.

    Known units (mm, cm, m; g, kg) convert exactly. Any other unit (the paper's abstract
    "units") is read as a relative scale: the assembly is made ``ABSTRACT_SIZE_M`` across and
    its total mass 1 kg. Quasi-static outcomes do not depend on either choice.
    """
    units = dict(units or {})
    lu, mu = units.get("length", "m"), units.get("mass", "kg")
    ls = LENGTH_UNITS.get(lu, ABSTRACT_SIZE_M / assembly_size(assembly))
    ms = MASS_UNITS.get(mu, 1.0 / sum(p.mass for p in assembly.parts))
    return ls, ms
