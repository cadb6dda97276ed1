"""Compiled input checks and the small pieces of the step around the QP: the checks of
``SingularityAwareController._check_q``, ``_seed`` and ``parse_target`` (as codes; the
Python checks then raise the same errors), ``_lead``, ``_scaled_stop``."""

from __future__ import annotations

import math

from spherify._jit import jit

from . import layout as L

__all__ = ["check_inputs", "seed", "lead", "scaled_stop", "stop_command"]

_Q_CLIP, _ORTHO_TOL = 0.02, 1e-6


@jit
def _check_q(q, JP, qc):
    """``q`` into ``qc`` (clipped into the limits where it is up to 0.02 rad outside them):
    ``(ok, clipped)``."""
    n = q.shape[0]
    inside = True
    for i in range(n):
        if not JP[L.JP_Q_MIN_TOL, i] <= q[i] <= JP[L.JP_Q_MAX_TOL, i]:
            inside = False
    if inside:
        qc[:] = q
        return True, False
    for i in range(n):
        a, b = JP[L.JP_Q_MIN, i], JP[L.JP_Q_MAX, i]
        if not (math.isfinite(q[i]) and a - _Q_CLIP <= q[i] <= b + _Q_CLIP):
            return False, False
    for i in range(n):
        a, b = JP[L.JP_Q_MIN, i], JP[L.JP_Q_MAX, i]
        v = a if a > q[i] else q[i]
        qc[i] = b if b < v else v
    return True, True


@jit
def _check_pose(T):
    """Whether ``T`` (4, 4) is a finite pose with last row (0, 0, 0, 1) and an orthonormal
    rotation of determinant +1 (to 1e-6)."""
    total = 0.0
    for i in range(4):
        row = 0.0
        for j in range(4):
            row += T[i, j]
        total += row
    if not math.isfinite(total):
        return False
    last = abs(T[3, 0]) + abs(T[3, 1]) + abs(T[3, 2]) + abs(T[3, 3] - 1.0)
    if last > _ORTHO_TOL:
        return False
    a, b, c, d, e, f, g, h, i = (
        T[0, 0], T[0, 1], T[0, 2], T[1, 0], T[1, 1], T[1, 2], T[2, 0], T[2, 1], T[2, 2]
    )  # fmt: skip
    err = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return err <= _ORTHO_TOL and det >= 0.0


@jit
def _finite(x):
    for v in x:
        if not math.isfinite(v):
            return False
    return True


@jit
def check_inputs(q, T, tw, has_tw, qdm, has_qdm, JP, stopping, qc):
    """The step's inputs checked in the Python step's order: ``(code, events)`` with code 0
    or a ``layout.BAD_*``; ``qc`` gets the (clipped) joint angles."""
    ok, clipped = _check_q(q, JP, qc)
    if not ok:
        return L.BAD_Q, 0
    events = (1 << L.EV_Q_OUTSIDE) if clipped else 0
    if has_qdm and not _finite(qdm):
        return L.BAD_QD_MEASURED, 0
    if not stopping:
        if not _check_pose(T):
            return L.BAD_TARGET, 0
        if has_tw and not _finite(tw):
            return L.BAD_TWIST, 0
    return 0, events


@jit
def seed(qdm, has_qdm, qd_prev, flags, JP):
    """``_seed``: on the first step after a reset the measured speeds, clipped into the
    speed limits, become the previous command; the events (``qd_measured_clipped``)."""
    events = 0
    if has_qdm and flags[L.F_SEEDED] == 0.0:
        for i in range(qdm.shape[0]):
            v = JP[L.JP_V_MAX, i]
            x = max(-v, min(v, qdm[i]))
            if x != qdm[i]:
                events = 1 << L.EV_QD_CLIPPED
            qd_prev[i] = x
    flags[L.F_SEEDED] = 1.0
    return events


@jit
def lead(q, qd_prev, q_ref, flags, P):
    """``_lead``: the integrated command ``q_ref`` (in place, rad) advanced by the last
    command and kept within ``max_command_lead_rad`` of ``q``; ``q`` after a reset."""
    if flags[L.F_HAS_REF] == 0.0:
        q_ref[:] = q
        flags[L.F_HAS_REF] = 1.0
        return
    dt, most = P[L.P_DT], P[L.P_MAX_LEAD]
    for i in range(q.shape[0]):
        r, x = q_ref[i] + qd_prev[i] * dt, q[i]
        q_ref[i] = x + (most if r - x > most else (-most if x - r > most else r - x))


@jit
def scaled_stop(qd_prev, lo, hi, out):
    """``_scaled_stop``: the previous command scaled down as far as the box allows, or each
    joint braked within the box where no common scale fits (into ``out``)."""
    a, b = 0.0, 1.0
    for i in range(qd_prev.shape[0]):
        p, lo_j, hi_j = qd_prev[i], lo[i], hi[i]
        if p > 0.0:
            x, y = lo_j / p, hi_j / p
            a, b = (x if x > a else a), (y if y < b else b)
        elif p < 0.0:
            x, y = hi_j / p, lo_j / p
            a, b = (x if x > a else a), (y if y < b else b)
        elif not lo_j <= 0.0 <= hi_j:
            a, b = 1.0, 0.0
    if a <= b:
        for i in range(qd_prev.shape[0]):
            out[i] = a * qd_prev[i]
    else:
        stop_command(lo, hi, out)


@jit
def stop_command(lo, hi, out):
    """``min(max(0, lo), hi)`` per joint (rad/s); whether it is nonzero."""
    moving = False
    for i in range(lo.shape[0]):
        v = lo[i] if lo[i] > 0.0 else 0.0
        out[i] = hi[i] if hi[i] < v else v
        if out[i] != 0.0:
            moving = True
    return moving
