"""Float arithmetic that gives the same bits on every machine, for code that decides.

Why: a decision (an argmin, a sort, a threshold) that compares floats flips when the
floats differ in their last bit, and a game diverges from there. IEEE-754 makes the basic
operations (``+ - * /`` and ``sqrt``) correctly rounded, so they give the same bits on any
x86-64 or ARM machine, scalar or vectorised. Everything else does not: a float matrix
product goes to the BLAS kernel the CPU selects (AVX-512, Haswell, Zen and Neon kernels
sum in different orders, with or without fused multiply-adds); numpy's ``arctan2``,
``arccos``, ``sin``, ``cos``, ``hypot`` come from SVML on AVX-512 machines and from libm
elsewhere; ``math``'s from the C library, which picks FMA variants per CPU.

So decision code (``herdteam.learning``, ``herdteam.tactics``, ``herdteam.baseline``,
``herdteam.opponents``, the cow model, the simulator's rules, the goal search) uses only
the basic operations and the functions here, which are built from nothing else:

- :func:`hypot`, :func:`dist` and :func:`hypot_np`: ``sqrt(x*x + y*y)``;
- :func:`atan2`, :func:`atan2_np`: a polynomial (Cephes' ``atan``) with the quadrant
  rules of C's ``atan2``, within about 2 ulp of the true value;
- :func:`sincos`: Cephes' ``sin`` and ``cos`` polynomials with a three-part reduction;
- :func:`angle_between` / :func:`angle_at_np`: the unsigned angle of two vectors in
  degrees, from ``atan2(|cross|, dot)`` (well conditioned everywhere, where ``acos`` of a
  cosine near 1 turns a last-bit difference into 1e-8 of a radian).

``tests/test_determinism.py`` checks that no decision module calls anything else (no
``@``, ``dot``, ``einsum``, ``linalg``, and no transcendental function of ``math`` or
numpy). It also replays the golden games under :func:`other_rounding`, which moves every
result of the functions here by up to two units in the last place, as a machine with
another libm would, and checks that not one action changes: no decision along those games
hinges on the last bits of these values.
"""

from __future__ import annotations

import contextlib
import math
import struct
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

PI = math.pi  # a literal: the same double everywhere
HALF_PI = PI / 2.0
QUARTER_PI = PI / 4.0
DEGREES_PER_RADIAN = 180.0 / PI
RADIANS_PER_DEGREE = PI / 180.0

# Cephes atan.c (double): atan(x) = x + x^3 P(x^2) / Q(x^2) on [0, 0.66].
_ATAN_P = (
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
)
_ATAN_Q = (
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
)
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - HALF_PI

# Cephes sin.c (double): sin and cos on [-pi/4, pi/4]; pi/4 in three parts.
_SIN = (
    1.58962301576546568060e-10,
    -2.50507477628578072866e-8,
    2.75573136213857245213e-6,
    -1.98412698295895385996e-4,
    8.33333333332211858878e-3,
    -1.66666666666666307295e-1,
)
_COS = (
    -1.13585365213876817300e-11,
    2.08757008419747316778e-9,
    -2.75573141792967388112e-7,
    2.48015872888517045348e-5,
    -1.38888888888730564116e-3,
    4.16666666666665929218e-2,
)
_DP1 = 7.85398125648498535156e-1
_DP2 = 3.77489470793079817668e-8
_DP3 = 2.69515142907905952645e-15
_FOUR_OVER_PI = 1.27323954473516268615

# --- another machine's rounding, for tests -------------------------------------------------

_OTHER: int | None = None  # the seed of other_rounding(), None in normal use


@contextlib.contextmanager
def other_rounding(seed: int) -> Iterator[None]:
    """Within the block, every result of this module's functions is moved by -2..+2 units
    in the last place, by a hash of its bits and ``seed``: results that are equal stay
    equal (a deterministic machine), results that differ in the last bits may swap order,
    as on a machine whose libm rounds otherwise. For tests only."""
    global _OTHER
    old, _OTHER = _OTHER, seed
    try:
        yield
    finally:
        _OTHER = old


_MIX = 0x9E3779B97F4A7C15  # 2^64 / golden ratio: a multiplicative hash


def perturbed() -> bool:
    """Inside :func:`other_rounding` (a compiled kernel, which cannot follow it, steps
    aside)."""
    return _OTHER is not None


def _shift(r: float) -> float:
    if r == 0.0 or not math.isfinite(r) or _OTHER is None:
        return r
    bits = int(struct.unpack("<q", struct.pack("<d", r))[0])
    h = (((bits ^ _OTHER) & 0xFFFFFFFFFFFFFFFF) * _MIX) & 0xFFFFFFFFFFFFFFFF
    k = (h >> 59) % 5 - 2
    return float(struct.unpack("<d", struct.pack("<q", bits + k))[0])


def _shift_np(r: FloatArray) -> FloatArray:
    if _OTHER is None:
        return r
    out = np.array(r, dtype=np.float64, copy=True)
    bits = out.view(np.int64)
    h = (bits.view(np.uint64) ^ np.uint64(_OTHER & 0xFFFFFFFFFFFFFFFF)) * np.uint64(_MIX)
    k = ((h >> np.uint64(59)) % np.uint64(5)).astype(np.int64) - 2
    ok = (out != 0.0) & np.isfinite(out)
    bits[ok] += k[ok]
    return out


def rounding(x: float) -> float:
    """The identity: marks ``x`` as a rounded result that a decision reads (under
    :func:`other_rounding` its last bits move)."""
    return x if _OTHER is None else _shift(x)


def rounding_np(x: FloatArray) -> FloatArray:
    """Elementwise :func:`rounding`."""
    return x if _OTHER is None else _shift_np(x)


# --- distances ------------------------------------------------------------------------------


def hypot(x: float, y: float) -> float:
    """sqrt(x*x + y*y): the same bits everywhere (``math.hypot`` is not)."""
    r = math.sqrt(x * x + y * y)
    return r if _OTHER is None else _shift(r)


def dist(p: tuple[float, float], q: tuple[float, float]) -> float:
    """The Euclidean distance of two points."""
    return hypot(p[0] - q[0], p[1] - q[1])


def hypot_np(x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
    """Elementwise sqrt(x*x + y*y) of float64 arrays (``np.hypot`` may use SVML)."""
    a = np.asarray(x, dtype=np.float64)
    b = np.asarray(y, dtype=np.float64)
    r: FloatArray = np.sqrt(a * a + b * b)
    return r if _OTHER is None else _shift_np(r)


# --- angles ---------------------------------------------------------------------------------


def _atan_reduced(z: float) -> float:
    zz = z * z
    p = (((_ATAN_P[0] * zz + _ATAN_P[1]) * zz + _ATAN_P[2]) * zz + _ATAN_P[3]) * zz + _ATAN_P[4]
    q = ((((zz + _ATAN_Q[0]) * zz + _ATAN_Q[1]) * zz + _ATAN_Q[2]) * zz + _ATAN_Q[3]) * zz
    q += _ATAN_Q[4]
    return z * (zz * p / q) + z


def _atan_pos(t: float) -> float:
    """atan(t) for t >= 0."""
    if t > _T3P8:
        return HALF_PI + (_atan_reduced(-1.0 / t) + _MOREBITS)
    if t <= 0.66:
        return _atan_reduced(t)
    return QUARTER_PI + (_atan_reduced((t - 1.0) / (t + 1.0)) + 0.5 * _MOREBITS)


def atan2(y: float, x: float) -> float:
    """The angle of (x, y) in radians, in [-pi, pi], as C's atan2 (signed zeros aside)."""
    if x == 0.0:
        r = 0.0 if y == 0.0 else math.copysign(HALF_PI, y)
    else:
        a = _atan_pos(abs(y) / abs(x))
        if x < 0.0:
            a = PI - a
        r = math.copysign(a, y) if y != 0.0 else (a if x > 0.0 else PI)
    return r if _OTHER is None else _shift(r)


def atan_constants() -> FloatArray:
    """:func:`atan2`'s constants for a compiled copy of it (``herdteam.kernels``): the five
    P and five Q coefficients, tan(3 pi / 8), the extra bits of pi / 2, pi, pi / 2, pi / 4
    (read-only)."""
    out = np.array([*_ATAN_P, *_ATAN_Q, _T3P8, _MOREBITS, PI, HALF_PI, QUARTER_PI])
    out.flags.writeable = False
    return out


#: :func:`atan_constants`, made once
ATAN_CONSTANTS = atan_constants()


def _atan_reduced_np(z: FloatArray) -> FloatArray:
    zz = z * z
    p = (((_ATAN_P[0] * zz + _ATAN_P[1]) * zz + _ATAN_P[2]) * zz + _ATAN_P[3]) * zz + _ATAN_P[4]
    q = ((((zz + _ATAN_Q[0]) * zz + _ATAN_Q[1]) * zz + _ATAN_Q[2]) * zz + _ATAN_Q[3]) * zz
    q += _ATAN_Q[4]
    out: FloatArray = z * (zz * p / q) + z
    return out


#: Up to this many elements :func:`atan2_np` loops over :func:`atan2` (the same values):
#: forty ufunc calls cost more than a few scalar evaluations.
_SMALL = 24


#: A compiled elementwise atan2 (``herdteam.kernels.atan2``: flat y, flat x and
#: :func:`atan_constants` in, the angles out), which callers may pass in.
CompiledAtan2 = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


def atan2_np(
    y: npt.ArrayLike, x: npt.ArrayLike, compiled: CompiledAtan2 | None = None
) -> FloatArray:
    """Elementwise :func:`atan2` (the same values, element by element); by ``compiled``
    where a caller passes it (this module imports no compiled code: the simulator uses it
    and does not load numba), except inside :func:`other_rounding`."""
    yy = np.asarray(y, dtype=np.float64)
    xx = np.asarray(x, dtype=np.float64)
    yy, xx = np.broadcast_arrays(yy, xx)
    if compiled is not None and _OTHER is None:
        flat_y = np.array(yy, dtype=np.float64, order="C").reshape(-1)
        flat_x = np.array(xx, dtype=np.float64, order="C").reshape(-1)
        return compiled(flat_y, flat_x, ATAN_CONSTANTS).reshape(yy.shape)
    if yy.size <= _SMALL:
        flat = [atan2(a, b) for a, b in zip(yy.ravel().tolist(), xx.ravel().tolist(), strict=True)]
        return np.array(flat, dtype=np.float64).reshape(yy.shape)
    ay, ax = np.abs(yy), np.abs(xx)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ax > 0.0, ay / np.where(ax > 0.0, ax, 1.0), 0.0)
        big = t > _T3P8
        mid = ~big & (t > 0.66)
        z = np.where(big, -1.0 / np.where(big, t, 1.0), np.where(mid, (t - 1.0) / (t + 1.0), t))
    core = _atan_reduced_np(z)
    a = np.where(
        big,
        HALF_PI + (core + _MOREBITS),
        np.where(mid, QUARTER_PI + (core + 0.5 * _MOREBITS), core),
    )
    a = np.where(xx < 0.0, PI - a, a)
    a = np.where(xx == 0.0, np.where(yy == 0.0, 0.0, HALF_PI), a)
    # the sign of y; y == 0 gives 0 for x >= 0 and pi for x < 0
    r: FloatArray = np.where(yy < 0.0, -a, np.where((yy == 0.0) & (xx >= 0.0), 0.0, a))
    return r if _OTHER is None else _shift_np(r)


def angle_between(ax: float, ay: float, bx: float, by: float) -> float:
    """The unsigned angle of vectors a and b in degrees, in [0, 180]; 0 if one is zero."""
    cross = ax * by - ay * bx
    dot = ax * bx + ay * by
    return atan2(abs(cross), dot) * DEGREES_PER_RADIAN


def signed_angle(ax: float, ay: float, bx: float, by: float) -> float:
    """The angle from vector a to vector b in degrees, in [-180, 180] (positive: from +x
    towards +y). Its sign is decided in fixed point: vectors that are parallel or
    opposite in exact arithmetic (a cross product within float noise of 0) give the
    positive angle on every machine, +180 for opposite ones."""
    cross = ax * by - ay * bx
    turn = atan2(abs(cross), ax * bx + ay * by) * DEGREES_PER_RADIAN
    return turn if fixed(cross) >= 0 else -turn


def angle_at_np(
    ax: FloatArray,
    ay: FloatArray,
    bx: FloatArray,
    by: FloatArray,
    compiled: CompiledAtan2 | None = None,
) -> FloatArray:
    """Elementwise :func:`angle_between` in radians (``compiled``: see :func:`atan2_np`)."""
    cross = ax * by - ay * bx
    dot = ax * bx + ay * by
    return atan2_np(np.abs(cross), dot, compiled)


def _poly6(c: tuple[float, ...], x: float) -> float:
    return ((((c[0] * x + c[1]) * x + c[2]) * x + c[3]) * x + c[4]) * x + c[5]


def sincos(theta: float) -> tuple[float, float]:
    """(sin, cos) of ``theta`` radians (|theta| up to a few thousand)."""
    sign_s = 1.0
    x = theta
    if x < 0.0:
        x, sign_s = -x, -1.0
    j = int(x * _FOUR_OVER_PI)
    y = float(j)
    if j & 1:
        j += 1
        y += 1.0
    j &= 7
    sign_c = 1.0
    if j > 3:
        j -= 4
        sign_s, sign_c = -sign_s, -sign_c
    if j > 1:
        sign_c = -sign_c
    z = ((x - y * _DP1) - y * _DP2) - y * _DP3
    zz = z * z
    s_poly = z + z * (zz * _poly6(_SIN, zz))
    c_poly = 1.0 - 0.5 * zz + zz * (zz * _poly6(_COS, zz))
    if j in (1, 2):
        s, c = c_poly, s_poly
    else:
        s, c = s_poly, c_poly
    s, c = sign_s * s, sign_c * c
    if _OTHER is not None:
        s, c = _shift(s), _shift(c)
    return s, c


def sincos_deg(degrees: float) -> tuple[float, float]:
    """(sin, cos) of an angle in degrees."""
    return sincos(degrees * RADIANS_PER_DEGREE)


def rotate(v: tuple[float, float], degrees: float) -> tuple[float, float]:
    """``v`` turned by ``degrees`` (positive: from +x towards +y)."""
    s, c = sincos_deg(degrees)
    return (v[0] * c - v[1] * s, v[0] * s + v[1] * c)


# --- fixed point --------------------------------------------------------------------------

#: Fixed point for decisions: whole 2^-20 of a unit (a cell, a degree, a cell squared).
#: Far above the float error of the quantities decided on (1e-13 for a distance of 100
#: cells) and far below what matters (a millionth of a cell), so values that are equal in
#: exact arithmetic compare equal, and the tie goes to the explicit rule of the caller.
FIXED_UNITS = 2**20


def fixed(x: float) -> int:
    """``x`` in whole 2^-20, rounded half up (the scaling by 2^20 is exact)."""
    return math.floor(x * FIXED_UNITS + 0.5)


def fixed_np(x: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Elementwise :func:`fixed`; +inf (and NaN) become the largest int64, -inf the
    smallest, so they still sort past every finite value."""
    a = np.asarray(x, dtype=np.float64)
    finite = np.isfinite(a)
    scaled = np.where(finite, a, 0.0) * float(FIXED_UNITS) + 0.5
    out: npt.NDArray[np.int64] = np.floor(scaled).astype(np.int64)
    if not finite.all():
        info = np.iinfo(np.int64)
        out[~finite] = np.where(a[~finite] < 0.0, info.min, info.max)
    return out


def fixed_dist(p: tuple[float, float], q: tuple[float, float]) -> int:
    """:func:`dist` in fixed point: compare distances with this."""
    return fixed(hypot(p[0] - q[0], p[1] - q[1]))


_HALF_UNIT = FIXED_UNITS // 2


def nearest_int(x: float) -> int:
    """``round(x)`` (halves to even) decided in fixed point: a point on a cell's edge in
    exact arithmetic (a slot at x.5) goes to the same cell on every machine."""
    q, r = divmod(math.floor(x * FIXED_UNITS + 0.5), FIXED_UNITS)  # fixed(x), inlined: hot
    return q + 1 if r > _HALF_UNIT or (r == _HALF_UNIT and q & 1) else q


def fixed_floor_div(x: float, unit: float) -> int:
    """floor(x / unit) decided in fixed point: a value equal in exact arithmetic to a
    multiple of ``unit`` (a bin edge) falls on the same side on every machine."""
    return fixed(x) // fixed(unit)


__all__ = [
    "ATAN_CONSTANTS",
    "DEGREES_PER_RADIAN",
    "FIXED_UNITS",
    "HALF_PI",
    "PI",
    "RADIANS_PER_DEGREE",
    "angle_at_np",
    "angle_between",
    "atan2",
    "atan2_np",
    "dist",
    "fixed",
    "fixed_dist",
    "fixed_floor_div",
    "fixed_np",
    "hypot",
    "hypot_np",
    "nearest_int",
    "other_rounding",
    "rotate",
    "rounding",
    "rounding_np",
    "signed_angle",
    "sincos",
    "sincos_deg",
]
