"""TCP pose and geometric Jacobian of a modified-DH arm on Python floats (the control loop's).

The same chain as ``models.DHModel`` of a modified table (``T_i = Rx(alpha_i) Tx(a_i) Rz(q_i)
Tz(d_i)``, joint i about z of frame i, then ``flange @ tcp``), written out joint by joint.
The table and the TCP offset are known at construction, so the chain is unrolled there into
straight-line code (:func:`_chain_source`) with the constants folded in: a term with a zero
factor (``a_i = 0``, ``d_i = 0``, ``alpha_i = 0``, a zero of the TCP offset) is left out, a
unit factor multiplies nothing, a twist of +-pi/2 only renames and negates axes, and the
first frame's axes are the constants they are. For the Panda this costs a third of the
joint-by-joint loop's time (and a fifteenth of the numpy version's).

``cos(alpha_i)`` and ``sin(alpha_i)`` below ``_ZERO`` in magnitude (``cos(pi/2) = 6e-17``
in floats) are taken as the zeros they stand for: the results move by ~1e-16.
"""

from __future__ import annotations

import math

import numpy as np

from .robots import RobotParams

__all__ = ["ChainKinematics"]

#: |cos alpha|, |sin alpha| below this are zeros (the rounding of alpha = +-pi/2, pi).
_ZERO = 1e-15


class ChainKinematics:
    """Kinematics of the modified-DH ``arm`` with the flange -> TCP offset ``tcp`` (4, 4)."""

    def __init__(self, arm: RobotParams, tcp=None):
        if not arm.modified:
            raise ValueError(f"{arm.name}: the float kinematics take a modified-DH table")
        links = [(float(a), float(d), float(alpha)) for a, d, alpha in zip(arm.a, arm.d, arm.alpha)]
        C = arm.flange_matrix @ (np.eye(4) if tcp is None else np.asarray(tcp, dtype=float))
        self.chain = (links, C[:3, :3].T.tolist(), C[:3, 3].tolist())
        self.source = _chain_source(*self.chain)
        namespace = {"cos": math.cos, "sin": math.sin}
        exec(compile(self.source, f"<ChainKinematics {arm.name}>", "exec"), namespace)
        self._pose_jacobian = namespace["pose_jacobian"]

    def pose_jacobian(self, q) -> tuple[tuple, tuple, list]:
        """``(p, R, J)`` at ``q`` (n floats, rad): TCP position (3 floats, m), rotation (9
        floats, row-major) and Jacobian rows [v (m/s); w (rad/s)] (6 n floats, row-major)."""
        return self._pose_jacobian(q)


# -- the code generator ------------------------------------------------------------------
# A value is a float constant or a signed variable ``(sign, name)`` (sign +-1): negating one
# or multiplying it by +-1 writes no code; a sum of products writes one assignment.


class _Writer:
    def __init__(self):
        self.lines: list[str] = []
        self._count = 0
        self._known: dict[str, tuple] = {}  # expression -> its value (written once)

    def name(self, prefix: str) -> str:
        self._count += 1
        return f"{prefix}{self._count}"

    def lin(self, terms, prefix="t"):
        """``sum(a * b for a, b in terms)`` as a value, left to right (zero terms dropped,
        constants folded into one leading constant), assigned to a new variable unless it is
        a constant or a single signed variable."""
        const = None
        parts = []  # (sign, text) of the non-constant terms
        for a, b in terms:
            if isinstance(a, float) and isinstance(b, float):
                if a * b != 0.0:
                    const = a * b if const is None else const + a * b
                continue
            if isinstance(a, float):
                a, b = b, a
            if isinstance(b, float):  # a variable times a constant
                if b == 0.0:
                    continue
                sign = a[0] if b > 0.0 else -a[0]
                text = a[1] if abs(b) == 1.0 else f"{abs(b)!r} * {a[1]}"
            else:
                sign, text = a[0] * b[0], f"{a[1]} * {b[1]}"
            parts.append((sign, text))
        if not parts:
            return 0.0 if const is None else const
        if const is None and len(parts) == 1 and " " not in parts[0][1]:
            return parts[0]  # a signed variable: no code
        sign = 1
        if const is not None:
            expr = repr(const)
        else:
            # Lead with the first positive term (b - a, not -a + b); all negative: -(a + b).
            first = next((i for i, (s, _) in enumerate(parts) if s > 0), None)
            if first is None:
                sign, parts, first = -1, [(1, t) for _, t in parts], 0
            expr = parts[first][1]
            parts = parts[:first] + parts[first + 1 :]
        for s, t in parts:
            expr += f" + {t}" if s > 0 else f" - {t}"
        if expr not in self._known:
            var = self.name(prefix)
            self.lines.append(f"    {var} = {expr}")
            self._known[expr] = var
        return (sign, self._known[expr])


def _neg(v):
    return -v if isinstance(v, float) else (-v[0], v[1])


def _text(v) -> str:
    if isinstance(v, float):
        return repr(v)
    return v[1] if v[0] > 0 else f"-{v[1]}"


def _snap(v: float) -> float:
    return 0.0 if abs(v) < _ZERO else v


def _chain_source(links, c_rot, c_pos, into: bool = False) -> str:
    """Source of ``pose_jacobian(q)`` for the modified-DH ``links`` ((a, d, alpha) per
    joint) and the constant flange -> TCP transform (``c_rot``: its rotation's columns,
    ``c_pos``: its translation). With ``into``: of ``pose_jacobian_into(q, p, R, J)``, the
    same operations writing into arrays (3, 9 and 6 n; for compiled code)."""
    w = _Writer()
    n = len(links)
    qs = [f"q{i}" for i in range(n)]
    w.lines.append(f"    {', '.join(qs)}{',' if n == 1 else ''} = q")
    x, y, z = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]
    p = [0.0, 0.0, 0.0]
    axes = []
    for i, (a, d, alpha) in enumerate(links):
        # R Rx(alpha): x stays, y' = ca y + sa z, z' = -sa y + ca z; the origin moves a x.
        if a != 0.0:
            p = [w.lin([(1.0, p[k]), (a, x[k])], "p") for k in range(3)]
        ca, sa = _snap(math.cos(alpha)), _snap(math.sin(alpha))
        if sa != 0.0 or ca != 1.0:
            y1 = [w.lin([(ca, y[k]), (sa, z[k])], "y") for k in range(3)]
            z = [w.lin([(ca, z[k]), (-sa, y[k])], "z") for k in range(3)]
        else:
            y1 = y
        # ... Rz(q): x'' = c x + s y', y'' = -s x + c y'; then d along z.
        c, s = (1, f"c{i}"), (1, f"s{i}")
        w.lines.append(f"    c{i} = cos(q{i})")
        w.lines.append(f"    s{i} = sin(q{i})")
        x, y = (
            [w.lin([(c, x[k]), (s, y1[k])], "x") for k in range(3)],
            [w.lin([(c, y1[k]), (_neg(s), x[k])], "y") for k in range(3)],
        )
        if d != 0.0:
            p = [w.lin([(1.0, p[k]), (d, z[k])], "p") for k in range(3)]
        axes.append((list(z), list(p)))
    t0, t1, t2 = (float(v) for v in c_pos)  # TCP = frame n's origin + R_n t
    e = [w.lin([(1.0, p[k]), (t0, x[k]), (t1, y[k]), (t2, z[k])], "e") for k in range(3)]
    # Column k of R_n C_R is R_n (column k of C_R) = c0 x + c1 y + c2 z.
    cols = [
        [w.lin([(float(c0), x[k]), (float(c1), y[k]), (float(c2), z[k])], "r") for k in range(3)]
        for c0, c1, c2 in c_rot
    ]
    R = [cols[j][i] for i in range(3) for j in range(3)]
    # Column i = [z_i x (p - o_i); z_i], then transposed to rows.
    rows = [[] for _ in range(6)]
    for zi, oi in axes:
        dv = [w.lin([(1.0, e[k]), (-1.0, oi[k])], "d") for k in range(3)]
        v = [
            w.lin([(zi[1], dv[2]), (_neg(zi[2]), dv[1])], "v"),
            w.lin([(zi[2], dv[0]), (_neg(zi[0]), dv[2])], "v"),
            w.lin([(zi[0], dv[1]), (_neg(zi[1]), dv[0])], "v"),
        ]
        for k in range(3):
            rows[k].append(v[k])
            rows[3 + k].append(zi[k])
    J = [_text(v) for row in rows for v in row]
    if into:
        outputs = [("p", map(_text, e)), ("R", map(_text, R)), ("J", J)]
        w.lines.extend(f"    {a}[{i}] = {v}" for a, vs in outputs for i, v in enumerate(vs))
        return "def pose_jacobian_into(q, p, R, J):\n" + "\n".join(w.lines) + "\n"
    w.lines.append(
        f"    return ({', '.join(_text(v) for v in e)}), ({', '.join(map(_text, R))}), ["
    )
    w.lines.extend(f"        {', '.join(J[r * n : (r + 1) * n])}," for r in range(6))
    w.lines.append("    ]")
    return "def pose_jacobian(q):\n" + "\n".join(w.lines) + "\n"
