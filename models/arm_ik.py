"""Numerical inverse kinematics of a redundant :class:`ArmParams` arm, nearest a reference.

The 7-DoF arm has a one-parameter family of solutions per pose, so there is no finite
list as for the UR (:mod:`models.ik`): :func:`solve_nearest` returns the solution the
damped Gauss-Newton iteration reaches from the reference configuration, its self-motion
pulled toward that reference (null-space term), inside the joint limits.
"""

from __future__ import annotations

import numpy as np

from .arm import ArmParams
from .chain import ChainModel
from .se3 import rotation_error
from .validation import as_config, as_pose

__all__ = ["solve_nearest"]


def _pose_error(T_goal: np.ndarray, T: np.ndarray) -> np.ndarray:
    """[position error (m); rotation vector of R_goal R^T (rad)], base frame."""
    return np.concatenate([T_goal[:3, 3] - T[:3, 3], rotation_error(T_goal[:3, :3], T[:3, :3])])


def solve_nearest(
    pose,
    arm: ArmParams,
    q_ref,
    *,
    tcp=None,
    tol: float = 1e-10,
    max_iter: int = 300,
    damping: float = 1e-3,
    seeds: int = 8,
    accept=None,
    rng_seed: int = 0,
) -> np.ndarray | None:
    """A configuration (n,) rad whose ``flange @ tcp`` pose is ``pose`` (4, 4) to ``tol``
    (m and rad), inside the joint limits, near ``q_ref`` (n,) rad; ``None`` if none found.

    The iteration starts at ``q_ref``, then, while it fails, at up to ``seeds - 1`` random
    perturbations of it (normal, 0.4 rad, seeded by ``rng_seed``); ``accept(q) -> bool``
    may reject a solution (e.g. one too close to a singular set), and the next start is
    tried. ``damping`` (m^2) regularises each step. Steps are projected onto the joint
    limits, so a pose whose solutions all lie on a limit converges slowly and may give
    ``None``.
    """
    if not isinstance(arm, ArmParams):
        raise ValueError(f"arm must be an ArmParams, got {type(arm).__name__}")
    T_goal = as_pose(pose, name="pose")
    q_ref = as_config(q_ref, arm.dof, name="q_ref")
    if q_ref.ndim != 1:
        raise ValueError(f"q_ref must have shape ({arm.dof},), got {q_ref.shape}")
    tcp = np.eye(4) if tcp is None else as_pose(tcp, name="tcp")
    chain = ChainModel(arm)
    lo, hi = np.array(arm.q_min), np.array(arm.q_max)
    rng = np.random.default_rng(rng_seed)
    for k in range(seeds):
        start = q_ref if k == 0 else np.clip(q_ref + rng.normal(0.0, 0.4, arm.dof), lo, hi)
        q = _iterate(chain, T_goal, tcp, start, q_ref, lo, hi, tol, max_iter, damping)
        if q is not None and (accept is None or accept(q)):
            return q
    return None


def _iterate(chain, T_goal, tcp, q, q_ref, lo, hi, tol, max_iter, damping):
    """Damped Gauss-Newton with a null-space pull toward ``q_ref``, clipped to the limits."""
    q = np.clip(np.array(q, dtype=float), lo, hi)
    eye6 = np.eye(6)
    for _ in range(max_iter):
        T, J = chain.fk_and_jacobian(q, tcp)
        e = _pose_error(T_goal, T)
        if np.abs(e).max() < tol:
            return q
        JJt = J @ J.T
        step = J.T @ np.linalg.solve(JJt + damping * eye6, e)
        if np.abs(e).max() > 1e-6:  # the pull's second-order error would stall the polish
            N = np.eye(q.size) - J.T @ np.linalg.solve(JJt + 1e-9 * eye6, J)
            step += 0.1 * N @ (q_ref - q)
        scale = max(1.0, float(np.abs(step).max()) / 0.3)  # at most 0.3 rad per joint
        q = np.clip(q + step / scale, lo, hi)
    T = chain.fk_and_jacobian(q, tcp)[0]
    return q if np.abs(_pose_error(T_goal, T)).max() < tol else None
