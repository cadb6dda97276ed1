"""``ArmParams``: a general n-DoF revolute arm described by a DH table (frozen dataclass).

Two conventions (flag ``modified``), row ``i`` = joint ``i`` (1-based in the text):

* standard DH: ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint ``i`` turns about z of
  frame ``i - 1`` (UR's tables, :mod:`models.robots`);
* modified (Craig) DH: ``T_i = Rx(alpha_i) Tx(a_i) Rz(q_i) Tz(d_i)``, where ``a_i``,
  ``alpha_i`` are Craig's ``a_{i-1}``, ``alpha_{i-1}`` listed on joint ``i``'s row, as Franka
  documents the Panda; joint ``i`` turns about z of frame ``i``.

The flange is the fixed transform ``flange`` (4 x 4) from frame n. SI units: m, rad, s, kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .robots import DEFAULT_QDD_MAX, ROBOTS, RobotParams, get_robot
from .validation import as_pose

__all__ = ["ArmParams", "PANDA", "ARMS", "get_arm", "ur_as_arm"]


def _vec(values, n: int, name: str) -> tuple[float, ...]:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries (one per joint), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class ArmParams:
    """Kinematic and dynamic parameters of an n-DoF revolute arm (m, rad, s, kg, N m).

    ``d``, ``a``, ``alpha``: the DH table, one entry per joint (see the module docstring for
    the two conventions); ``flange``: frame n -> flange (4 x 4, m). ``q_min``/``q_max``
    (rad), ``qd_max`` (rad/s), ``qdd_max`` (rad/s^2, default 5 rad/s^2 for every joint, as
    :data:`models.robots.DEFAULT_QDD_MAX`), ``tau_max`` (N m). ``masses`` (kg) and ``coms``
    (m, in the link frames of the table's convention) are optional (None when unpublished).
    Scalars broadcast to every joint.
    """

    name: str
    modified: bool
    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    q_min: tuple[float, ...]
    q_max: tuple[float, ...]
    qd_max: tuple[float, ...]
    tau_max: tuple[float, ...]
    qdd_max: tuple[float, ...] = DEFAULT_QDD_MAX
    flange: tuple[tuple[float, ...], ...] = field(default=tuple(map(tuple, np.eye(4))))
    masses: tuple[float, ...] | None = None
    coms: tuple[tuple[float, float, float], ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("name must be a non-empty string")
        if not isinstance(self.modified, bool):
            raise ValueError(f"modified must be a bool, got {type(self.modified).__name__}")
        n = np.asarray(self.d).size
        if n < 1:
            raise ValueError("the DH table must have at least one joint")
        for key in ("d", "a", "alpha", "q_min", "q_max", "qd_max", "qdd_max", "tau_max"):
            object.__setattr__(self, key, _vec(getattr(self, key), n, key))
        if any(lo >= hi for lo, hi in zip(self.q_min, self.q_max)):
            raise ValueError(f"q_min must be below q_max, got {self.q_min} / {self.q_max}")
        for key in ("qd_max", "qdd_max", "tau_max"):
            if any(v <= 0.0 for v in getattr(self, key)):
                raise ValueError(f"{key} must be positive, got {getattr(self, key)}")
        flange = as_pose(self.flange, name="flange")
        object.__setattr__(self, "flange", tuple(tuple(float(v) for v in row) for row in flange))
        if self.masses is not None:
            object.__setattr__(self, "masses", _vec(self.masses, n, "masses"))
            if any(m <= 0.0 for m in self.masses):
                raise ValueError(f"masses must be positive, got {self.masses}")
        if self.coms is not None:
            coms = np.asarray(self.coms, dtype=float)
            if coms.shape != (n, 3) or not np.all(np.isfinite(coms)):
                raise ValueError(f"coms must be finite with shape ({n}, 3), got {coms.shape}")
            object.__setattr__(self, "coms", tuple(tuple(float(v) for v in row) for row in coms))

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return len(self.d)

    @property
    def flange_matrix(self) -> np.ndarray:
        """Frame n -> flange as a (4, 4) array (m)."""
        return np.array(self.flange)

    @property
    def reach(self) -> float:
        """Upper bound of the distance from the shoulder (origin of DH frame 1) to the flange
        (m): the lengths of the link offsets after frame 1 (``hypot(a_i, d_i)``, rows
        2..n) and of the flange's offset, all in a line as if the arm were stretched. Scales
        the work cell (:mod:`sim.scene`). The Panda's is 0.986 m; the largest distance its
        joint limits allow is 0.858 m (Franka quotes 0.855 m)."""
        links = sum(math.hypot(a, d) for a, d in zip(self.a[1:], self.d[1:]))
        return links + float(np.linalg.norm(self.flange_matrix[:3, 3]))


def ur_as_arm(robot: RobotParams) -> ArmParams:
    """The UR arm ``robot`` as a standard-DH :class:`ArmParams` (flange = DH frame 6)."""
    if not isinstance(robot, RobotParams):
        raise ValueError(f"robot must be a RobotParams, got {type(robot).__name__}")
    return ArmParams(
        name=robot.name,
        modified=False,
        d=robot.dh_d,
        a=robot.dh_a,
        alpha=robot.dh_alpha,
        q_min=robot.q_min,
        q_max=robot.q_max,
        qd_max=robot.qd_max,
        qdd_max=robot.qdd_max,
        tau_max=robot.tau_max,
        masses=robot.masses,
        coms=robot.coms,
    )


_H = math.pi / 2.0
_PANDA_FLANGE = np.eye(4)
_PANDA_FLANGE[2, 3] = 0.107  # flange: d = 0.107 m along z of frame 7 (Franka's DH table)

#: Franka Emika Panda (FER), 7 DoF, modified (Craig) DH.
PANDA = ArmParams(
    name="panda",
    modified=True,
    # Kinematics: Franka Control Interface docs, "Robot and interface specifications",
    # Denavit-Hartenberg parameters (rows joint 1..7; the flange row is ``flange``).
    a=(0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088),
    d=(0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0),
    alpha=(0.0, -_H, _H, _H, -_H, _H, _H),
    flange=_PANDA_FLANGE,
    # Limits: same page, "Limits for Panda" (joint space): q_min/q_max (rad),
    # dq_max (rad/s), ddq_max (rad/s^2), tau_max (N m).
    q_min=(-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
    q_max=(2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
    qd_max=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
    qdd_max=(15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
    tau_max=(87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
    # Link masses (kg) and centres of mass (m, in the modified-DH link frames, which coincide
    # with franka_description's link frames): the identified values of Gaz, Cognetti, Oliva,
    # Robuffo Giordano and De Luca, "Dynamic Identification of the Franka Emika Panda Robot
    # With Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4),
    # 2019, as published in franka_description and mujoco_menagerie's panda.xml.
    masses=(4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522),
    coms=(
        (3.875e-03, 2.081e-03, -4.762e-02),
        (-3.141e-03, -2.872e-02, 3.495e-03),
        (2.7518e-02, 3.9252e-02, -6.6502e-02),
        (-5.317e-02, 1.04419e-01, 2.7454e-02),
        (-1.1953e-02, 4.1065e-02, -3.8437e-02),
        (6.0149e-02, -1.4117e-02, -1.0517e-02),
        (1.0517e-02, -4.252e-03, 6.1597e-02),
    ),
)

#: The built-in general arms, by lower-case name.
ARMS: dict[str, ArmParams] = {PANDA.name: PANDA}


def get_arm(name: str) -> ArmParams:
    """The built-in arm ``name``: ``"panda"`` or any UR name of :data:`models.ROBOTS`."""
    if not isinstance(name, str):
        raise ValueError(f"arm name must be a string, got {type(name).__name__}")
    key = name.strip().lower().replace("-", "").replace("_", "")
    if key in ARMS:
        return ARMS[key]
    if key in ROBOTS:
        return ur_as_arm(get_robot(key))
    raise ValueError(f"unknown arm {name!r}; known arms: {', '.join([*ARMS, *ROBOTS])}")
