"""The joint cutter's geometry as an immutable, validated value.

Conventions (frames, angles, home posture): ``docs/conventions.md``. All lengths are in
millimetres, the encoder scales in millimetres per count, offsets in counts, angles in radians.

Every kinematic function takes a :class:`DeviceGeometry` as its first argument; nothing reads
a global. A calibration perturbs a field with :meth:`DeviceGeometry.replace` and evaluates the
kinematics again::

    g2 = geometry.replace(R=geometry.R + 0.1)

The kernels' derived constants come from one function, :func:`kernel_constants`, that works on
floats (once per geometry) and on arrays of parameter values (a batch of perturbed geometries
for Monte Carlo or a calibration's Jacobian), so both paths share one formula.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from .._arrays import described
from ..errors import InvalidInputError

__all__ = ["DEFAULT_DEVICE_FILE", "PARAMETER_NAMES", "STROKE_TOLERANCE", "DeviceGeometry",
           "kernel_constants", "require_geometry"]

#: Lengths within this distance (mm) outside a stroke limit are accepted (rounding of the
#: inverse kinematics at a limit), 1 pm: far below any encoder's resolution.
STROKE_TOLERANCE = 1e-9

#: Largest length accepted, mm (10 m): beyond it a value is a unit typed wrong, and its squares
#: would lose the device's millimetres in rounding.
MAX_LENGTH = 1e4
#: Largest encoder scale accepted, mm per count.
MAX_KAPPA = 10.0
#: Largest encoder offset accepted, counts.
MAX_OFFSET = 1e9

#: Name of the device file that ships inside the package (the spec's illustrative geometry).
DEFAULT_DEVICE_FILE = "default_device.toml"

#: The kinematic parameters, in the order of the mechanism's parameter vector.
PARAMETER_NAMES = ("R", "L", "L2", "R1", "r1_home", "Rc", "kappa1", "kappa2", "e1_offset",
                   "e2_offset")
_NUMERIC_FIELDS = (*PARAMETER_NAMES, "r1_min", "r1_max", "r2_min", "r2_max")


class _Constants(NamedTuple):
    """Derived numbers the kernels need (floats, or arrays for a batch of parameters)."""

    R: Any
    L: Any
    L2: Any
    Rc: Any
    K1: Any  # L1^2 + R1^2, mm^2
    K2: Any  # 2 L1 R1, mm^2
    cos0: Any
    sin0: Any
    cos3: Any
    sin3: Any
    Lc: Any
    D0: Any  # (R^2 + 2 L2^2) / (2 L2), mm (eq. 14's right-hand side at r2 = 0, s1 = 0)
    inv2L2: Any  # 1 / (2 L2), 1/mm
    r1_zero: Any  # r1 at E1 = 0: r1_home + kappa1 e1_offset, mm
    r2_zero: Any  # r2 at E2 = 0: R + kappa2 e2_offset, mm
    kappa1: Any
    kappa2: Any
    # stroke limits widened by STROKE_TOLERANCE (1e-9 mm)
    r1_lo: float
    r1_hi: float
    r2_lo: float
    r2_hi: float
    # reciprocals: the kernels multiply by them (a division costs several products)
    inv_R: Any
    inv_L: Any
    inv_Lc: Any
    inv_kappa1: Any
    inv_kappa2: Any
    # (R, L2, K1, 1/K2, cos0, sin0, D0, inv2L2) packed once for trig_from_lengths
    lengths_trig: tuple[Any, ...]
    # the single-point path's constants, packed so that it unpacks them in one step
    scalar_forward: tuple[Any, ...]  # r1_zero, kappa1, r2_zero, kappa2, strokes, lengths_trig, L
    scalar_inverse: tuple[Any, ...]  # R, R^2, 1/R, L, 1/L, K1, K2, cos0, sin0, L2, zeros,
    #                                  1/kappas, strokes


def kernel_constants(values: Any, stroke: tuple[tuple[float, float], tuple[float, float]],
                     *, numpy_scalars: bool = False) -> _Constants:
    """The kernels' constants from parameter values in :data:`PARAMETER_NAMES` order.

    ``values`` is a sequence of 10 floats, or an array (..., 10) of parameter vectors (the
    constants are then arrays of shape (...)). No trigonometric call: cos(theta0) = r1_home / L1,
    sin(theta0) = R1 / L1, cos(theta3) = L / Lc, sin(theta3) = Rc / Lc. With ``numpy_scalars``
    one vector gives numpy scalars (a degenerate vector then gives inf or NaN, under the
    caller's ``numpy.errstate``, instead of Python's ZeroDivisionError).

    The encoder model: ``r_i = r_i,home + kappa_i (E_i + e_i_offset)`` with r2_home = R, so
    ``r_i = r_i,zero + kappa_i E_i``.
    """
    batch = isinstance(values, np.ndarray) and values.ndim > 1
    parts: tuple[Any, ...] = (tuple(values[..., i] for i in range(10)) if batch
                              else tuple(np.float64(x) if numpy_scalars else float(x)
                                         for x in values))
    sqrt: Any = np.sqrt if batch or numpy_scalars else math.sqrt
    (a0, a1), (b0, b1) = stroke
    R, L, L2, R1, r1h, Rc, k1, k2, o1, o2 = parts
    return derive_constants(R, L, L2, R1, r1h, Rc, k1, k2, o1, o2, a0, a1, b0, b1, sqrt)


def derive_constants(R: Any, L: Any, L2: Any, R1: Any, r1h: Any, Rc: Any, k1: Any, k2: Any,
                     o1: Any, o2: Any, a0: float, a1: float, b0: float, b1: float,
                     sqrt: Any) -> _Constants:
    """The kernels' constants from the ten parameters (floats or arrays) and the strokes
    [a0, a1], [b0, b1] (mm), with ``sqrt`` given (numpy's, math's, or a compiled one: the
    compiled backend derives each trial's constants with this very function). Lengths are
    ``sqrt(a^2 + b^2)``, not ``hypot`` (four times faster compiled; no overflow below 1e150
    mm)."""
    L1, Lc = sqrt(r1h * r1h + R1 * R1), sqrt(L * L + Rc * Rc)
    K1, K2 = L1 * L1 + R1 * R1, 2.0 * L1 * R1
    cos0, sin0 = r1h / L1, R1 / L1
    D0 = (R * R + 2.0 * L2 * L2) / (2.0 * L2)
    inv2L2 = 0.5 / L2
    tol = STROKE_TOLERANCE
    r1_zero, r2_zero = r1h + k1 * o1, R + k2 * o2
    r1_lo, r1_hi, r2_lo, r2_hi = a0 - tol, a1 + tol, b0 - tol, b1 + tol
    inv_R, inv_L, inv_Lc, inv_K2 = 1.0 / R, 1.0 / L, 1.0 / Lc, 1.0 / K2
    inv_k1, inv_k2 = 1.0 / k1, 1.0 / k2
    return _Constants(
        R, L, L2, Rc, K1, K2, cos0, sin0, L / Lc, Rc / Lc, Lc, D0, inv2L2, r1_zero, r2_zero, k1,
        k2, r1_lo, r1_hi, r2_lo, r2_hi, inv_R, inv_L, inv_Lc, inv_k1, inv_k2,
        (R, L2, K1, inv_K2, cos0, sin0, D0, inv2L2),
        (r1_zero, k1, r2_zero, k2, r1_lo, r1_hi, r2_lo, r2_hi, R, L2, K1, inv_K2, cos0, sin0,
         D0, inv2L2, L),
        (R, R * R, inv_R, L, inv_L, K1, K2, cos0, sin0, L2, r1_zero, r2_zero, inv_k1, inv_k2,
         r1_lo, r1_hi, r2_lo, r2_hi))


@dataclasses.dataclass(frozen=True)
class DeviceGeometry:
    """Dimensions, encoder model and stroke limits of the joint-cutting device.

    Parameters
    ----------
    R : float
        Yoke length |OP|, mm.
    L : float
        Handle length |PC|, mm.
    L2 : float
        |PP2| = |OO2|, mm: where the up-down actuator meets the handle, and where its base sits.
    R1 : float
        |OP1|, mm: where the left-right actuator meets the yoke.
    r1_home : float
        Left-right actuator length in the home posture, mm.
    Rc : float
        Blade radius, mm.
    kappa1, kappa2 : float
        Actuator travel per encoder count, mm/count (non-zero; its sign is the counting
        direction).
    r1_min, r1_max, r2_min, r2_max : float
        Stroke limits of the two actuators, mm. Each stroke must contain the home length.
    name : str
        A label shown in reports.
    e1_offset, e2_offset : float
        Encoder offsets, counts: ``r_i = r_i,home + kappa_i (E_i + e_i_offset)``, so the home
        posture is reached at ``E_i = -e_i_offset`` (nominal 0: the encoders read 0 at home).
    home_frame : (float, float) or None
        Origin of the home frame, (x, z) mm in the device frame; None means C in the home
        posture, (L, R). A calibrated device file states it, so that the frame measurements
        are expressed in does not move with estimated R or L.

    Raises
    ------
    InvalidInputError
        A non-numeric, non-finite, non-positive or inconsistent value, naming the field.

    Notes
    -----
    The up-down actuator's home length is ``r2_home = R`` (the home posture makes O O2 P2 P a
    rectangle); its base is O2 = (L2, 0) and the left-right actuator's base is
    O1 = (-r1_home, R1), both in the device frame O-XZ.
    """

    R: float
    L: float
    L2: float
    R1: float
    r1_home: float
    Rc: float
    kappa1: float
    kappa2: float
    r1_min: float
    r1_max: float
    r2_min: float
    r2_max: float
    name: str = "unnamed device"
    e1_offset: float = 0.0
    e2_offset: float = 0.0
    home_frame: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for f in _NUMERIC_FIELDS:
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise _bad(f, v, "must be a number (a float or an integer)")
            try:
                v = float(v)
            except OverflowError:
                raise _bad(f, v, "is beyond the range of a float") from None
            if not math.isfinite(v):
                raise _bad(f, v, "must be finite")
            object.__setattr__(self, f, v)
        if not isinstance(self.name, str):
            raise _bad("name", self.name, "must be a text (the label reports show)")
        for f in ("R", "L", "L2", "R1", "r1_home", "r1_min", "r2_min"):
            if getattr(self, f) <= 0.0:
                raise _bad(f, getattr(self, f), "must be a positive length in mm")
        for f in ("R", "L", "L2", "R1", "r1_home", "Rc", "r1_min", "r1_max", "r2_min", "r2_max"):
            if getattr(self, f) > MAX_LENGTH:
                raise _bad(f, getattr(self, f), f"is longer than {MAX_LENGTH:g} mm: not a "
                           "length of this device (a unit typed wrong?)")
        for f in ("kappa1", "kappa2"):
            if abs(getattr(self, f)) > MAX_KAPPA:
                raise _bad(f, getattr(self, f), f"moves an actuator more than {MAX_KAPPA:g} mm "
                           "per count: not an encoder's scale (a unit typed wrong?)")
        for f in ("e1_offset", "e2_offset"):
            if abs(getattr(self, f)) > MAX_OFFSET:
                raise _bad(f, getattr(self, f), f"exceeds {MAX_OFFSET:g} counts: not an "
                           "encoder's offset from homing")
        if self.Rc < 0.0:
            raise _bad("Rc", self.Rc, "must be a length >= 0 mm")
        for f in ("kappa1", "kappa2"):
            if getattr(self, f) == 0.0:
                raise _bad(f, 0.0, "must be non-zero (mm per count; the sign sets the direction)")
        for i, home, what in ((1, self.r1_home, "r1_home"), (2, self.R, "r2_home = R")):
            lo, hi = getattr(self, f"r{i}_min"), getattr(self, f"r{i}_max")
            if not lo < hi:
                raise _bad(f"r{i}_max", hi,
                           f"stroke r{i} = [{lo:g}, {hi:g}] mm is empty (max <= min)")
            if not lo <= home <= hi:
                field = f"r{i}_min" if home < lo else f"r{i}_max"
                raise _bad(field, getattr(self, field),
                           f"stroke r{i} = [{lo:g}, {hi:g}] mm does not contain the home length "
                           f"{what} = {home:g} mm")
        if self.home_frame is not None:
            try:
                if isinstance(self.home_frame, str | bytes) or not all(
                        isinstance(c, numbers.Real) and not isinstance(c, bool)
                        for c in self.home_frame):
                    raise TypeError(self.home_frame)
                hx, hz = (float(c) for c in self.home_frame)
            except (TypeError, ValueError, OverflowError):
                raise _bad("home_frame", self.home_frame, "must be two numbers (x, z) in mm"
                           ) from None
            if not (math.isfinite(hx) and math.isfinite(hz)):
                raise _bad("home_frame", self.home_frame, "must be finite")
            if max(abs(hx), abs(hz)) > MAX_LENGTH:
                raise _bad("home_frame", self.home_frame, f"lies more than {MAX_LENGTH:g} mm "
                           "from the device: not this device's frame")
            object.__setattr__(self, "home_frame", (hx, hz))

    # ----------------------------------------------------------------- derived values
    @property
    def L1(self) -> float:
        """|OO1|, mm: distance from O to the left-right actuator's base."""
        return math.hypot(self.r1_home, self.R1)

    @property
    def theta0(self) -> float:
        """Angle of the left-right actuator's base, rad: ``atan2(R1, r1_home)`` (paper eq. 7)."""
        return math.atan2(self.R1, self.r1_home)

    @property
    def Lc(self) -> float:
        """|PE|, mm: ``sqrt(L^2 + Rc^2)`` (paper eq. 2)."""
        return math.hypot(self.L, self.Rc)

    @property
    def theta3(self) -> float:
        """Angle between PC and PE, rad: ``atan2(Rc, L)`` (paper eq. 2)."""
        return math.atan2(self.Rc, self.L)

    @property
    def r2_home(self) -> float:
        """Up-down actuator length in the home posture, mm (= R)."""
        return self.R

    @property
    def o1(self) -> tuple[float, float]:
        """Base O1 of the left-right actuator, (x, z) mm in the device frame."""
        return (-self.r1_home, self.R1)

    @property
    def o2(self) -> tuple[float, float]:
        """Base O2 of the up-down actuator, (x, z) mm in the device frame."""
        return (self.L2, 0.0)

    @property
    def centre_home(self) -> tuple[float, float]:
        """Blade centre C in the home posture, (x, z) mm in the device frame: (L, R)."""
        return (self.L, self.R)

    @property
    def home_origin(self) -> tuple[float, float]:
        """Origin of the home frame, (x, z) mm in the device frame: :attr:`home_frame` if
        stated, else C in the home posture, (L, R)."""
        return self.home_frame if self.home_frame is not None else self.centre_home

    @property
    def counts_home(self) -> tuple[float, float]:
        """Encoder counts at the home posture, (-e1_offset, -e2_offset)."""
        return (-self.e1_offset, -self.e2_offset)

    @property
    def stroke(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((r1_min, r1_max), (r2_min, r2_max)), mm."""
        return ((self.r1_min, self.r1_max), (self.r2_min, self.r2_max))

    @property
    def parameter_values(self) -> tuple[float, ...]:
        """The kinematic parameters in :data:`PARAMETER_NAMES` order."""
        return tuple(getattr(self, n) for n in PARAMETER_NAMES)

    @cached_property
    def constants(self) -> _Constants:
        """Derived constants used by the kinematic kernels (computed once, Python floats)."""
        return kernel_constants(self.parameter_values, self.stroke)

    def replace(self, **changes: Any) -> DeviceGeometry:
        """Return a copy with some fields changed (validated again), e.g. for calibration.

        Raises
        ------
        InvalidInputError
            A key that is not a field (naming the fields), or a value the field refuses.
        """
        fields = [f.name for f in dataclasses.fields(self)]
        for key in changes:
            if key not in fields:
                raise InvalidInputError(f"unknown field {key!r} of DeviceGeometry (fields: "
                                        f"{', '.join(fields)})", name=key)
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Fields and derived values, lengths in mm and angles in degrees (for display)."""
        d: dict[str, Any] = dataclasses.asdict(self)
        d["home_frame"] = list(self.home_origin)
        d.update(L1=self.L1, theta0_deg=math.degrees(self.theta0), Lc=self.Lc,
                 theta3_deg=math.degrees(self.theta3), r2_home=self.r2_home,
                 o1=list(self.o1), o2=list(self.o2), centre_home=list(self.centre_home))
        return d


def require_geometry(g: object) -> DeviceGeometry:
    """``g`` itself when it is a :class:`DeviceGeometry` (the first argument of every function
    of the joint cutter's kinematics).

    Raises
    ------
    InvalidInputError
        Anything else (None, a dict, a JointCutter: its ``.geometry`` is one), naming it.
    """
    if isinstance(g, DeviceGeometry):
        return g
    hint = (" (a JointCutter: give its .geometry)"
            if isinstance(getattr(g, "geometry", None), DeviceGeometry) else "")
    raise InvalidInputError(f"g must be a DeviceGeometry (kinverify.default_geometry(), "
                            f"load_geometry(FILE) or DeviceGeometry(...)), got "
                            f"{type(g).__name__} {described(g)}{hint}", name="g")


def _bad(field: str, value: object, detail: str) -> InvalidInputError:
    return InvalidInputError(f"{field} = {value!r}: {detail}", name=field)
