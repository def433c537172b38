"""Closed-form kernels of the device's kinematics, free of trigonometric calls.

Each kernel is plain arithmetic on floats *or* numpy arrays, with the square
root passed in (``numpy.sqrt`` for arrays, ``math.sqrt`` for scalars, a compiled
square root for :mod:`kinverify.joint_cutter._compiled`), so one formula serves the
vectorized API, the scalar fast path and the compiled loops. No kernel validates
anything: an impossible posture gives NaN (numpy) or ValueError (math), which the
callers turn into an error or a mask.

A posture is carried as the four numbers ``s1, c1, s2, c2`` (sine and cosine of
theta1 and theta2); angles are taken with ``atan2`` only when asked for.
Derivations: ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .geometry import _Constants

Sqrt = Callable[[Any], Any]


def trig_from_lengths(k: _Constants, r1: Any, r2: Any, sqrt: Sqrt) -> tuple[Any, Any, Any, Any]:
    """(s1, c1, s2, c2) from actuator lengths r1, r2 (mm): paper eq. 12 and 14-16.

    theta1 - theta0 = asin(s) on the principal branch (cos >= 0, as eq. 12); theta2 on the
    branch of eq. 16 (theta2 + theta4 = asin(D)), written without trigonometric calls:
    with a = L2 - R s1, b = R c1 and N^2 = a^2 + b^2, eq. 14 reads a c2 + b s2 = d and
    ``(c2, s2) = (a d + b q, b d - a q) / N^2`` with ``q = sqrt(N^2 - d^2)``.
    """
    R, L2, K1, inv_K2, cos0, sin0, D0, inv2L2 = k.lengths_trig
    s = (r1 * r1 - K1) * inv_K2
    c = sqrt(1.0 - s * s)
    s1 = s * cos0 + c * sin0
    c1 = c * cos0 - s * sin0
    a = L2 - R * s1
    b = R * c1
    n2 = a * a + b * b
    d = D0 - r2 * r2 * inv2L2 - R * s1
    q = sqrt(n2 - d * d)
    inv_n2 = 1.0 / n2   # one division, two products: divisions are the kernel's slowest step
    return s1, c1, (b * d - a * q) * inv_n2, (a * d + b * q) * inv_n2


def lengths_from_trig(k: _Constants, s1: Any, c1: Any, s2: Any, c2: Any,
                      sqrt: Sqrt) -> tuple[Any, Any]:
    """Actuator lengths (r1, r2), mm, from a posture: paper eq. 7 and eq. 9."""
    R, L2, K1, K2, cos0, sin0 = k.R, k.L2, k.K1, k.K2, k.cos0, k.sin0
    r1 = sqrt(K1 + K2 * (s1 * cos0 - c1 * sin0))
    u = R * s1 + L2 * c2 - L2
    w = R * c1 - L2 * s2
    return r1, sqrt(u * u + w * w)


def elbow_from_point(k: _Constants, x: Any, z: Any, length: float, inv_length: float,
                     sqrt: Sqrt) -> tuple[Any, Any, Any, Any]:
    """Joint P = (px, pz) and the unit vector (ux, uz) from P to a point at ``length`` from P
    (``inv_length`` = 1 / length).

    Intersects |OP| = R with |P - (x, z)| = length on the branch that holds the home
    posture (P to the left of the ray O -> point, seen with +X right and +Z up).
    """
    R2 = k.R * k.R
    rho2 = x * x + z * z
    inv_rho2 = 1.0 / rho2
    a = (rho2 + R2 - length * length) * (0.5 * inv_rho2)
    h = sqrt(R2 * inv_rho2 - a * a)
    px = a * x - h * z
    pz = a * z + h * x
    return px, pz, (x - px) * inv_length, (z - pz) * inv_length


def trig_from_centre(k: _Constants, x: Any, z: Any, sqrt: Sqrt) -> tuple[Any, Any, Any, Any]:
    """(s1, c1, s2, c2) from the blade centre C = (x, z), mm, device frame."""
    px, pz, ux, uz = elbow_from_point(k, x, z, k.L, k.inv_L, sqrt)
    return px * k.inv_R, pz * k.inv_R, -uz, ux


def trig_from_edge(k: _Constants, x: Any, z: Any, sqrt: Sqrt) -> tuple[Any, Any, Any, Any]:
    """(s1, c1, s2, c2) from the blade edge E = (x, z), mm, device frame.

    E - P = Lc (cos w, -sin w) with w = theta2 - theta3, so theta2 = w + theta3.
    """
    px, pz, ux, uz = elbow_from_point(k, x, z, k.Lc, k.inv_Lc, sqrt)
    return px * k.inv_R, pz * k.inv_R, k.sin3 * ux - k.cos3 * uz, k.cos3 * ux + k.sin3 * uz


def centre_from_trig(k: _Constants, s1: Any, c1: Any, s2: Any, c2: Any) -> tuple[Any, Any]:
    """Blade centre C, (x, z) mm in the device frame: paper eq. 1."""
    return k.R * s1 + k.L * c2, k.R * c1 - k.L * s2


def edge_from_trig(k: _Constants, s1: Any, c1: Any, s2: Any, c2: Any) -> tuple[Any, Any]:
    """Blade edge E, (x, z) mm in the device frame: paper eq. 2, i.e. C + Rc (s2, c2)."""
    return (k.R * s1 + k.L * c2 + k.Rc * s2, k.R * c1 - k.L * s2 + k.Rc * c2)


def in_stroke(k: _Constants, r1: Any, r2: Any) -> Any:
    """Both lengths (mm) inside their strokes, widened by STROKE_TOLERANCE (NaN is outside)."""
    return (r1 >= k.r1_lo) & (r1 <= k.r1_hi) & (r2 >= k.r2_lo) & (r2 <= k.r2_hi)


def centre_from_counts(k: _Constants, e1: Any, e2: Any, sqrt: Sqrt) -> tuple[Any, Any, Any]:
    """C = (x, z), mm in the device frame, from encoder counts, and whether it is valid.

    The paper's direct kinematics (eq. 17, 12, 16, 1): valid where both lengths are in their
    strokes and the linkage can be assembled.
    """
    r1 = k.r1_zero + k.kappa1 * e1
    r2 = k.r2_zero + k.kappa2 * e2
    s1, c1, s2, c2 = trig_from_lengths(k, r1, r2, sqrt)
    x, z = centre_from_trig(k, s1, c1, s2, c2)
    return x, z, in_stroke(k, r1, r2) & (s2 == s2)


def counts_from_centre(k: _Constants, x: Any, z: Any, sqrt: Sqrt) -> tuple[Any, Any, Any]:
    """Float counts (E1, E2) that put C at (x, z), mm in the device frame, and whether valid.

    Valid where C is within reach (else NaN) and both lengths are in their strokes.
    """
    s1, c1, s2, c2 = trig_from_centre(k, x, z, sqrt)
    r1, r2 = lengths_from_trig(k, s1, c1, s2, c2, sqrt)
    return ((r1 - k.r1_zero) * k.inv_kappa1, (r2 - k.r2_zero) * k.inv_kappa2,
            in_stroke(k, r1, r2))
