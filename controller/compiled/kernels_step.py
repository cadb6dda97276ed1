"""The compiled control step: ``SingularityAwareController.step`` (solver daqp, no
smoothing) as one call, with the same float operations in the same order as the Python
step; its matrix products through numpy's own BLAS (:mod:`.blas`), so the commands agree bit
for bit nearly always (to rounding otherwise: the side-picking solve sums in its own order).
:func:`step_kernel` is the UR family's; :mod:`.kernels_chain` compiles the same step with a
modified-DH chain's kinematics (the Panda).

Arrays (:mod:`controller.compiled.layout`): ``q`` (n) rad, ``T`` (4, 4) the target pose,
``tw`` (6) its twist, ``qdm`` (n) the measured speeds; ``S`` the state, ``P``/``JP``/``SP``
the parameters, ``O`` the outcome, ``W`` scratch; ``qp_f``, ``qp_i``, ``work``: the QP
(:class:`controller.compiled.daqp_c.DaqpBuffers`).
"""

from __future__ import annotations

import numpy as np

from spherify._jit import jit

from . import layout as L
from .blas import NO_TRANS, ROW_MAJOR, TRANS, dgemv, fma
from .daqp_c import qp_solve, qp_views
from .kernels_checks import check_inputs, lead, scaled_stop, seed, stop_command
from .kernels_posture import posture_add
from .kernels_rows import barrier_rows, joint_bounds, needs_task_velocity, task_velocity
from .kernels_ur import decoupling_point, rotation_vector, task_twist, unwind, ur_floats

__all__ = ["step_kernel", "accept", "objective"]

_BOX_TOL = _ROW_TOL = 1e-6


@jit
def accept(x, lo, hi, G, h, on, SP):
    """``SingularityAwareController._accept``: clip ``x`` into the box in place and return
    True, or False unless it is finite, in the box to 1e-6 and meets every row that is on."""
    n, m = x.shape[0], G.shape[0]
    for i in range(n):
        v, a, b = x[i], lo[i], hi[i]
        if not (a - v <= _BOX_TOL and v - b <= _BOX_TOL):
            return False
    done, Gx = False, np.empty(0)
    for k in range(SP.shape[0]):
        if on[k, 0] == 0.0:
            continue
        if SP[k, L.SP_KIND] == L.KIND_ANGLE:
            j = int(SP[k, L.SP_JOINT])
            gx = G[k, j] * x[j]
        else:
            if not done:
                Gx = np.empty(m)
                gp, xp, yp = G.ctypes.data, x.ctypes.data, Gx.ctypes.data
                dgemv(ROW_MAJOR, NO_TRANS, m, n, 1.0, gp, n, xp, 1, 0.0, yp, 1)
                done = True
            gx = Gx[k]
        if not gx - h[k] <= _ROW_TOL:
            return False
    for i in range(n):
        v = lo[i] if lo[i] > x[i] else x[i]
        x[i] = hi[i] if hi[i] < v else v
    return True


@jit
def objective(J, neg_v, P, H, f, WJ):
    """``H = J^T W J + damping I`` (n, n) and ``f = -(W J)^T v_des`` (n) from the task
    Jacobian ``J`` (6 n, row-major) and ``-v_des`` (6); W = diag(1, 1, 1, rho2 x 3); ``WJ``
    (6 n) scratch. Summed as numpy's BLAS sums the Python step's products (:mod:`.blas`)."""
    n = f.shape[0]
    rho2, damping = P[L.P_RHO2], P[L.P_DAMPING]
    for r in range(6):
        w = 1.0 if r < 3 else rho2
        for j in range(n):
            WJ[r * n + j] = J[r * n + j] * w
    for i in range(n):
        for j in range(n):
            s = 0.0
            for r in range(6):
                s = fma(J[r * n + i], WJ[r * n + j], s)
            H[i, j] = s + (damping if i == j else 0.0)
    dgemv(
        ROW_MAJOR, TRANS, 6, n, 1.0, WJ.ctypes.data, n, neg_v.ctypes.data, 1, 0.0, f.ctypes.data, 1
    )


@jit
def _solve(same_G, qp_f, qp_i, work, n, m, SP, on, P, tries):
    """One solve of the QP in the buffers with its check (the first ``P_FAIL_SOLVES`` of a
    step count as failed: a test of the fallback chain); ``tries`` (1) counts them."""
    H, f, G, bu, bl, x, lam = qp_views(qp_f, n, m)
    flag = qp_solve(same_G, qp_i, work)
    tries[0] += 1
    if tries[0] <= P[L.P_FAIL_SOLVES] or flag != 1:
        return False
    return accept(x, bl[:n], bu[:n], G, bu[n:], on, SP)


@jit
def _fallback(qd_prev, qp_f, qp_i, work, n, m, SP, on, P, tries):
    """``SingularityAwareController._fallback``: the escapes relaxed, then the least-speed
    stop within the box and rows, then the previous command scaled; the events."""
    H, f, G, bu, bl, x, lam = qp_views(qp_f, n, m)
    events = 0
    for level in range(3):
        alpha = (0.5, 0.25, 0.0)[level]
        relaxed = False
        for k in range(SP.shape[0]):
            if on[k, 3] != 0.0:
                relaxed = True
                floor, allowed = on[k, 1], on[k, 2]
                bu[n + k] = floor if floor > alpha * allowed else alpha * allowed
        if not relaxed:
            break
        events |= 1 << (L.EV_RELAXED + level)
        if _solve(True, qp_f, qp_i, work, n, m, SP, on, P, tries):
            return events
    H[:, :] = 0.0
    for i in range(n):
        H[i, i] = 1.0
    f[:] = 0.0
    if _solve(True, qp_f, qp_i, work, n, m, SP, on, P, tries):
        return events | (1 << L.EV_BRAKE_QP)
    scaled_stop(qd_prev, bl[:n], bu[:n], x)
    return events | (1 << L.EV_BRAKE_SCALED)


@jit
def kinematics_views(W, n):
    """``(J, p, R, B, z4)``: where the kinematics of a step go in the scratch ``W``."""
    at = 6 * n + 6
    return (
        W[: 6 * n],
        W[at : at + 3],
        W[at + 3 : at + 12],
        W[at + 12 : at + 15],
        W[at + 15 : at + 18],
    )


@jit
def _task(q, T, tw, has_tw, flags, P, W, n):
    """The task's ``-v_des`` (W[6n:6n+6]) at ``q`` for the target ``T`` (tasks.TcpTask /
    DecoupledTask) from the kinematics in ``W`` (:func:`kinematics_views`, computed by the
    caller); the TCP errors into W (d: 3, angle: returned)."""
    J, neg_v = W[: 6 * n], W[6 * n : 6 * n + 6]
    at = 6 * n + 6
    p, R, B, z4 = W[at : at + 3], W[at + 3 : at + 12], W[at + 12 : at + 15], W[at + 15 : at + 18]
    e, d, tp, tR = (
        W[at + 18 : at + 21],
        W[at + 21 : at + 24],
        W[at + 24 : at + 27],
        W[at + 27 : at + 36],
    )
    Bt, twb = W[at + 36 : at + 39], W[at + 39 : at + 45]
    dh, tool = P[L.P_DH : L.P_DH + 6], P[L.P_TOOL : L.P_TOOL + 14]
    for i in range(3):
        tp[i] = T[i, 3]
        for j in range(3):
            tR[3 * i + j] = T[i, j]
    decoupled = P[L.P_DECOUPLED] != 0.0
    angle = rotation_vector(tR, R, e)
    for i in range(3):
        d[i] = tp[i] - p[i]
    unwinding = flags[L.F_UNWINDING] != 0.0
    unwinding = unwind(e, angle, q, J, n, P[L.P_LAST_LO], P[L.P_LAST_HI], unwinding)
    flags[L.F_UNWINDING] = 1.0 if unwinding else 0.0
    twb[:] = tw
    if decoupled:
        decoupling_point(dh, tool, tp, tR, q[0], q[4], z4, Bt)
        if has_tw:
            rx, ry, rz = Bt[0] - tp[0], Bt[1] - tp[1], Bt[2] - tp[2]
            ax, ay, az = tw[3], tw[4], tw[5]
            twb[0] = tw[0] + (ay * rz - az * ry)
            twb[1] = tw[1] + (az * rx - ax * rz)
            twb[2] = tw[2] + (ax * ry - ay * rx)
        for i in range(3):
            Bt[i] = Bt[i] - B[i]
        err = Bt
    else:
        err = d
    kp_pos, kp_rot, v_max, w_max = P[L.P_KP_POS], P[L.P_KP_ROT], P[L.P_V_MAX], P[L.P_W_MAX]
    task_twist(err, e, twb, has_tw, kp_pos, kp_rot, v_max, w_max, neg_v)
    return angle, d, unwinding


@jit
def ur_kinematics(q, P, decoupled, p, R, J, B, z4):
    """The UR family's :data:`kinematics` (``kernels_ur.ur_floats``)."""
    ur_floats(P[L.P_DH : L.P_DH + 6], P[L.P_TOOL : L.P_TOOL + 14], q, decoupled, p, R, J, B, z4)


#: The pose kinematics of :func:`step_kernel` (``kernels_chain`` compiles the same step
#: with a modified-DH chain's in its place).
kinematics = ur_kinematics


@jit
def step_kernel(q_in, T, tw, has_tw, qdm, has_qdm, S, P, JP, SP, O, W, qp_f, qp_i, work):
    """One control step (``SingularityAwareController.step``) with the pose kinematics
    ``kinematics(q, P, decoupled, p, R, J, B, z4)``: the command (n, rad/s), and the
    outcome in ``O`` (its code negative for a bad input: nothing changed then)."""
    n, ms, m = q_in.shape[0], SP.shape[0], int(P[L.P_N_SETS])
    qd_prev, q_ref = S[:n], S[n : 2 * n]
    sides, rows_on = S[2 * n : 2 * n + ms], S[2 * n + ms : 2 * n + 2 * ms]
    flags = S[2 * n + 2 * ms : 2 * n + 2 * ms + L.FLAGS]
    posture = S[2 * n + 2 * ms + L.FLAGS : 3 * n + 2 * ms + L.FLAGS]
    pos_lo, pos_hi, prev, q = O[:n], O[n : 2 * n], O[2 * n : 3 * n], O[3 * n : 4 * n]
    out = O[4 * n :]
    stopping = flags[L.F_STOPPING] != 0.0
    code, events = check_inputs(q_in, T, tw, has_tw, qdm, has_qdm, JP, stopping, q)
    if code < 0:
        out[L.O_CODE] = code
        return np.empty(0)
    events |= seed(qdm, has_qdm, qd_prev, flags, JP)
    if P[L.P_HAS_POSTURE] != 0.0 and flags[L.F_HAS_POSTURE] == 0.0:
        posture[:] = q
        flags[L.F_HAS_POSTURE] = 1.0
    lead(q, qd_prev, q_ref, flags, P)
    prev[:] = qd_prev
    H, f, G, bu, bl, x, lam = qp_views(qp_f, n, m)
    lo, hi, h = bl[:n], bu[:n], bu[n:]
    has_pos = joint_bounds(q, q_ref, qd_prev, JP, P, lo, hi, pos_lo, pos_hi)
    out[L.O_HAS_POS] = 1.0 if has_pos else 0.0
    out[L.O_SOLVED], out[L.O_INSIDE], out[L.O_ERR_ANGLE] = 0.0, 0.0, 0.0
    if stopping:
        qd = np.empty(n)
        moving = stop_command(lo, hi, qd)
        out[L.O_CODE] = L.CODE_STOPPING if moving else L.CODE_STOPPED
        out[L.O_EVENTS] = events
        qd_prev[:] = qd
        return qd
    J, p, R, B, z4 = kinematics_views(W, n)
    qt = q  # the task's q: where a lagging plant is heading (config.task_lookahead_s)
    if P[L.P_LOOKAHEAD] != 0.0:
        qt = W[W.shape[0] - n :]
        for i in range(n):
            qt[i] = q[i] + P[L.P_LOOKAHEAD] * qd_prev[i]
    kinematics(qt, P, P[L.P_DECOUPLED] != 0.0, p, R, J, B, z4)
    angle, d, unwinding = _task(qt, T, tw, has_tw, flags, P, W, n)
    if unwinding:
        events |= 1 << L.EV_UNWINDING
    at = 6 * n + 51
    WJ = W[at + 4 * n + 4 * ms + n * (n + 1) : W.shape[0] - n]
    objective(W[: 6 * n], W[6 * n : 6 * n + 6], P, H, f, WJ)
    if P[L.P_HAS_POSTURE] != 0.0 and P[L.P_POSTURE_WEIGHT] > 0.0:
        systems = S[3 * n + 2 * ms + L.FLAGS :].reshape((2, n, n))
        J = W[: 6 * n].reshape((6, n))
        posture_add(H, f, J, q, posture, qd_prev, systems, flags, JP, P, WJ[:n])
    tv = W[at : at + n]
    scratch = W[at + n : at + 4 * n].reshape((3, n))
    on = W[at + 4 * n : at + 4 * n + 4 * ms].reshape((ms, 4))
    lu = W[at + 4 * n + 4 * ms : at + 4 * n + 4 * ms + n * (n + 1)].reshape((n, n + 1))
    if needs_task_velocity(q, SP, sides):
        task_velocity(H, f, tv, lu)
    inside, changed = barrier_rows(
        q, qd_prev, lo, hi, q_ref, SP, P, JP, sides, rows_on, G, h, tv, scratch, on
    )
    tries = np.zeros(1)
    code = L.CODE_TRACKING
    if not _solve(not changed, qp_f, qp_i, work, n, m, SP, on, P, tries):
        code = L.CODE_FALLBACK
        events |= _fallback(qd_prev, qp_f, qp_i, work, n, m, SP, on, P, tries)
    qd = x.copy()
    qd_prev[:] = qd
    out[L.O_CODE], out[L.O_SOLVED], out[L.O_INSIDE], out[L.O_EVENTS] = code, 1.0, inside, events
    out[L.O_ERR_ANGLE] = angle
    out[L.O_ERR_D : L.O_ERR_D + 3] = d
    return qd
