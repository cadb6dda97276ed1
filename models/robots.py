"""Robot parameters of the UR e-Series family (frozen dataclasses).

DH convention (UR's official one): ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``, ``a1 = a4 = a5 = a6 = 0``, ``d2 = d3 = 0``.

Sources of the numbers:

* DH lengths, link masses and centres of mass: Universal Robots, "DH parameters for
  calculations of kinematics and dynamics" (the table reproduced in shared/DESIGN.md).
* Maximum joint speeds: the e-Series / UR20 / UR30 technical specifications.
* Joint torques: UR's published joint sizes (size 0..5 gearboxes); used by the MuJoCo plant.
* Acceleration limits: UR does not publish them. The default, 5 rad/s^2 for every joint, is
  ``max_acceleration`` of Universal Robots' own ``ur_moveit_config/config/joint_limits.yaml``
  and sits well below what the joints can do at rated payload; it makes a speed reversal
  of the base (2 x 2.09 rad/s) take 0.84 s. Override with :meth:`RobotParams.with_limits`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = [
    "RobotParams",
    "UR3E",
    "UR5E",
    "UR10E",
    "UR16E",
    "UR20",
    "UR30",
    "ROBOTS",
    "get_robot",
]

_TWO_PI = 2.0 * math.pi
_DEG = math.pi / 180.0

#: Default joint acceleration limit (rad/s^2), ur_moveit_config's joint_limits.yaml.
DEFAULT_QDD_MAX = 5.0


def _vec(values, n: int, name: str) -> tuple[float, ...]:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {np.shape(values)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class RobotParams:
    """Kinematic and dynamic parameters of a 6-DoF UR-type arm (SI units: m, rad, s, kg).

    ``q_min``/``q_max`` are joint position limits (rad), ``qd_max`` speed limits (rad/s),
    ``qdd_max`` acceleration limits (rad/s^2), ``tau_max`` joint torque limits (N m),
    ``masses`` link masses (kg) and ``coms`` centres of mass in the DH link frames (m).
    """

    name: str
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float
    q_min: tuple[float, ...]
    q_max: tuple[float, ...]
    qd_max: tuple[float, ...]
    qdd_max: tuple[float, ...]
    tau_max: tuple[float, ...]
    masses: tuple[float, ...]
    coms: tuple[tuple[float, float, float], ...] = field(repr=False)

    def __post_init__(self) -> None:
        for key in ("d1", "a2", "a3", "d4", "d5", "d6"):
            if not math.isfinite(getattr(self, key)):
                raise ValueError(f"{key} must be finite")
        n = self.dof
        for key in ("q_min", "q_max", "qd_max", "qdd_max", "tau_max", "masses"):
            object.__setattr__(self, key, _vec(getattr(self, key), n, key))
        coms = np.asarray(self.coms, dtype=float)
        if coms.shape != (n, 3):
            raise ValueError(f"coms must have shape ({n}, 3), got {coms.shape}")
        object.__setattr__(self, "coms", tuple(tuple(float(v) for v in row) for row in coms))
        if any(lo >= hi for lo, hi in zip(self.q_min, self.q_max)):
            raise ValueError(f"q_min must be below q_max, got {self.q_min} / {self.q_max}")
        for key in ("qd_max", "qdd_max", "tau_max", "masses"):
            if any(v <= 0.0 for v in getattr(self, key)):
                raise ValueError(f"{key} must be positive, got {getattr(self, key)}")
        if abs(self.a3) >= abs(self.a2):
            # The closed-form q2 = f(q3) parametrisation (models.singularities) relies on it.
            raise ValueError("|a3| must be smaller than |a2| (true for every UR arm)")

    @property
    def dof(self) -> int:
        return 6

    @property
    def dh_d(self) -> tuple[float, ...]:
        """DH offsets d_i (m)."""
        return (self.d1, 0.0, 0.0, self.d4, self.d5, self.d6)

    @property
    def dh_a(self) -> tuple[float, ...]:
        """DH lengths a_i (m)."""
        return (0.0, self.a2, self.a3, 0.0, 0.0, 0.0)

    @property
    def dh_alpha(self) -> tuple[float, ...]:
        """DH twists alpha_i (rad)."""
        h = math.pi / 2.0
        return (h, 0.0, 0.0, h, -h, 0.0)

    @property
    def wrist_radius(self) -> float:
        """r = |B - flange| = sqrt(d5^2 + d6^2) (m), paper Eq. 1b."""
        return math.hypot(self.d5, self.d6)

    @property
    def reach(self) -> float:
        """Upper bound of the distance from the shoulder axis to the flange (m)."""
        return abs(self.a2) + abs(self.a3) + math.hypot(self.d4, self.d5) + self.d6

    def with_limits(
        self,
        *,
        q_min=None,
        q_max=None,
        qd_max=None,
        qdd_max=None,
    ) -> RobotParams:
        """A copy with some limits replaced (scalars broadcast to every joint)."""
        changes = {}
        for key, value in (
            ("q_min", q_min),
            ("q_max", q_max),
            ("qd_max", qd_max),
            ("qdd_max", qdd_max),
        ):
            if value is not None:
                changes[key] = tuple(np.broadcast_to(np.asarray(value, float), (self.dof,)))
        return replace(self, **changes)


def _ur(name, d1, a2, a3, d4, d5, d6, qd_max_deg, tau_max, masses, coms) -> RobotParams:
    # Joint ranges: +-2 pi except the elbow, +-pi (ur_description joint_limits.yaml; beyond
    # that the forearm collides with the upper arm).
    q_max = (_TWO_PI, _TWO_PI, math.pi, _TWO_PI, _TWO_PI, _TWO_PI)
    return RobotParams(
        name=name,
        d1=d1,
        a2=a2,
        a3=a3,
        d4=d4,
        d5=d5,
        d6=d6,
        q_min=tuple(-v for v in q_max),
        q_max=q_max,
        qd_max=tuple(v * _DEG for v in qd_max_deg),
        qdd_max=(DEFAULT_QDD_MAX,) * 6,
        tau_max=tau_max,
        masses=masses,
        coms=coms,
    )


UR3E = _ur(
    "ur3e", 0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921,
    (180, 180, 180, 360, 360, 360),
    (56, 56, 28, 12, 12, 12),
    (1.98, 3.4445, 1.437, 0.871, 0.805, 0.261),
    ((0, -0.02, 0), (0.13, 0, 0.1157), (0.05, 0, 0.0238), (0, 0, 0.01), (0, 0, 0.01),
     (0, 0, -0.02)),
)  # fmt: skip

UR5E = _ur(
    "ur5e", 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996,
    (180, 180, 180, 180, 180, 180),
    (150, 150, 150, 28, 28, 28),
    (3.761, 8.058, 2.846, 1.37, 1.3, 0.365),
    ((0, -0.02561, 0.00193), (0.2125, 0, 0.11336), (0.15, 0, 0.0265), (0, -0.0018, 0.01634),
     (0, 0.0018, 0.01634), (0, 0, -0.001159)),
)  # fmt: skip

UR10E = _ur(
    "ur10e", 0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655,
    (120, 120, 180, 180, 180, 180),
    (330, 330, 150, 54, 54, 54),
    (7.369, 13.051, 3.989, 2.1, 1.98, 0.615),
    ((0.021, 0, 0.027), (0.38, 0, 0.158), (0.24, 0, 0.068), (0, 0.007, 0.018),
     (0, 0.007, 0.018), (0, 0, -0.026)),
)  # fmt: skip

UR16E = _ur(
    "ur16e", 0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655,
    (120, 120, 180, 180, 180, 180),
    (330, 330, 150, 54, 54, 54),
    (7.369, 10.45, 4.321, 2.18, 2.033, 0.907),
    ((0, -0.016, 0.030), (0.302, 0, 0.160), (0.194, 0, 0.065), (0, -0.009, 0.011),
     (0, 0.018, 0.012), (0, 0, -0.044)),
)  # fmt: skip

# UR20 / UR30: link masses from UR's dynamics table (the UR30 shares the UR20's joints and
# housings). Their centres of mass are estimates (links' mid-length, offsets scaled from the
# UR10e), used only by the MuJoCo plant; joint torques are those of the size-5/4 joints.
UR20 = _ur(
    "ur20", 0.2363, -0.8620, -0.7287, 0.2010, 0.1593, 0.1543,
    (120, 120, 150, 210, 210, 210),
    (738, 738, 433, 150, 150, 150),
    (16.343, 29.632, 7.879, 3.054, 3.126, 0.846),
    ((0, -0.0610, 0.0062), (0.5226, 0, 0.2098), (0.3234, 0, 0.0439), (0, -0.0071, 0.0161),
     (0, 0.0071, 0.0161), (0, 0, -0.0341)),
)  # fmt: skip

UR30 = _ur(
    "ur30", 0.2363, -0.6370, -0.5037, 0.2010, 0.1593, 0.1543,
    (120, 120, 150, 210, 210, 210),
    (738, 738, 433, 150, 150, 150),
    (16.343, 29.632, 7.879, 3.054, 3.126, 0.846),
    ((0, -0.0610, 0.0062), (0.3800, 0, 0.2098), (0.2500, 0, 0.0439), (0, -0.0071, 0.0161),
     (0, 0.0071, 0.0161), (0, 0, -0.0341)),
)  # fmt: skip

#: Every built-in robot, by lower-case name.
ROBOTS: dict[str, RobotParams] = {r.name: r for r in (UR3E, UR5E, UR10E, UR16E, UR20, UR30)}


def get_robot(name: str) -> RobotParams:
    """The built-in robot called ``name`` (case-insensitive, e.g. ``"ur10e"``)."""
    if not isinstance(name, str):
        raise ValueError(f"robot name must be a string, got {type(name).__name__}")
    key = name.strip().lower().replace("-", "").replace("_", "")
    if key not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(ROBOTS)}")
    return ROBOTS[key]
