"""``exp``, ``atan2`` and ``asin`` written in arithmetic and selects, so that they compute in SIMD
with the loop over lanes that calls them. A libm call inside a vectorised loop is made one lane
at a time (LLVM scalarises it: numba has no vector math library here, SVML is absent), and at
15 to 41 ns a call these were most of the 6-DoF step. numpy's own ufuncs do the same with their
SIMD loops, which is why the two backends already differ in the last bit.

Accuracy, measured against libm (``math``) in ``tests/kernels/test_kernels_vmath.py`` (10^6 to
10^7 arguments per function, densest where the reductions switch): within 1 ulp for ``exp``, 2
for ``atan2`` and 3 for ``asin``. In a loop over lanes they took 5.7, 7.7 and 9.1 ns per value,
libm 15, 41 and 30 ns (one run, side by side, loaded machine). NaN in, NaN out; signed zeros
follow C99; infinite arguments are not supported by ``atan2`` (a non-finite vehicle state is an
error before it is used).

Methods (textbook, e.g. Muller, *Elementary Functions*, 2016): ``exp`` reduces by ln 2 with a
two-part constant (Cody & Waite) and sums its Taylor series to degree 14, then scales by 2^n
built from the exponent bits; ``atan2`` reduces to atan(s/b), s <= b the smaller and larger of
|x| and |y|, then to |z| <= tan(pi/8) through atan(s/b) = pi/4 + atan((s - b)/(s + b)), sums the
series to z^43, and adds the octant's multiple of pi/4 carried in two parts.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

#: ln 2 split so that n * LN2_HI is exact for |n| < 2^20 (its low 21 bits are zero; fdlibm's
#: constants) and log2(e).
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
LOG2E = 1.44269504088896338700e00
#: exp's argument range: below it the result is 0, above it inf (and n stays an int64).
EXP_LOW, EXP_HIGH = -746.0, 710.0
TAN_PI_8 = 0.41421356237309504880
PI, PI_2, PI_4 = math.pi, math.pi / 2, math.pi / 4
#: What the float64 pi, pi/2 and pi/4 leave out (pi - float64(pi), and its halves).
PI_LO, PI_2_LO, PI_4_LO = 1.2246467991473532e-16, 6.123233995736766e-17, 3.061616997868383e-17
#: 1/k! for k = 14 .. 2 (exp's Taylor series, highest first).
_EXP_SERIES = tuple(1.0 / math.factorial(k) for k in range(14, 1, -1))
#: (-1)^k / (2k + 1) for k = 21 .. 1 (atan's series, highest first).
_ATAN_SERIES = tuple((-1.0) ** k / (2 * k + 1) for k in range(21, 0, -1))


@intrinsic
def _bits_to_float(typingctx, bits):
    """The float64 whose IEEE bits are the int64 ``bits`` (a bitcast, vectorisable)."""
    signature = types.float64(types.int64)

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return signature, codegen


@intrinsic
def _float_to_bits(typingctx, value):
    """The IEEE bits of the float64 ``value`` as an int64 (a bitcast, vectorisable)."""
    signature = types.int64(types.float64)

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return signature, codegen


@njit(cache=True, error_model="numpy", inline="always")
def _negative(x):
    """The sign bit of x (true for -0.0; ``math.copysign`` is a libm call)."""
    return _float_to_bits(x) < 0


@njit(cache=True, error_model="numpy", inline="always")
def _pow2(n):
    """2^n for an integer-valued float n in [-1022, 1023]."""
    return _bits_to_float((types.int64(n) + 1023) << 52)


@njit(cache=True, error_model="numpy", inline="always")
def exp(x):
    """e^x (see the module docstring)."""
    xc = min(max(x, EXP_LOW), EXP_HIGH)
    n = math.floor(xc * LOG2E + 0.5)
    r = (xc - n * LN2_HI) - n * LN2_LO  # |r| <= ln(2)/2 plus rounding
    # Horner, written out: a loop inside the function would be the lanes' inner loop, and
    # LLVM vectorises only innermost loops.
    p = _EXP_SERIES[0]
    p = p * r + _EXP_SERIES[1]
    p = p * r + _EXP_SERIES[2]
    p = p * r + _EXP_SERIES[3]
    p = p * r + _EXP_SERIES[4]
    p = p * r + _EXP_SERIES[5]
    p = p * r + _EXP_SERIES[6]
    p = p * r + _EXP_SERIES[7]
    p = p * r + _EXP_SERIES[8]
    p = p * r + _EXP_SERIES[9]
    p = p * r + _EXP_SERIES[10]
    p = p * r + _EXP_SERIES[11]
    p = p * r + _EXP_SERIES[12]
    p = (p * r + 1.0) * r + 1.0
    half = math.floor(0.5 * n)  # two factors keep each power in the normal range
    value = p * _pow2(half) * _pow2(n - half)
    return value if x == x else x


@njit(cache=True, error_model="numpy", inline="always")
def _atan_small(z):
    """atan z for |z| <= tan(pi/8), by its series."""
    z2 = z * z
    p = _ATAN_SERIES[0]
    p = p * z2 + _ATAN_SERIES[1]
    p = p * z2 + _ATAN_SERIES[2]
    p = p * z2 + _ATAN_SERIES[3]
    p = p * z2 + _ATAN_SERIES[4]
    p = p * z2 + _ATAN_SERIES[5]
    p = p * z2 + _ATAN_SERIES[6]
    p = p * z2 + _ATAN_SERIES[7]
    p = p * z2 + _ATAN_SERIES[8]
    p = p * z2 + _ATAN_SERIES[9]
    p = p * z2 + _ATAN_SERIES[10]
    p = p * z2 + _ATAN_SERIES[11]
    p = p * z2 + _ATAN_SERIES[12]
    p = p * z2 + _ATAN_SERIES[13]
    p = p * z2 + _ATAN_SERIES[14]
    p = p * z2 + _ATAN_SERIES[15]
    p = p * z2 + _ATAN_SERIES[16]
    p = p * z2 + _ATAN_SERIES[17]
    p = p * z2 + _ATAN_SERIES[18]
    p = p * z2 + _ATAN_SERIES[19]
    p = p * z2 + _ATAN_SERIES[20]
    return z + z * (z2 * p)


@njit(cache=True, error_model="numpy", inline="always")
def atan2(y, x):
    """The angle of (x, y) in [-pi, pi], for finite arguments (see the module docstring)."""
    ax, ay = abs(x), abs(y)
    big, small = max(ax, ay), min(ax, ay)
    # atan(small/big) in [0, pi/4]; above tan(pi/8), as pi/4 + atan((s - b)/(s + b)) with the
    # quotient taken straight from s and b (one rounding, not two through s/b).
    reduce = small > TAN_PI_8 * big
    z = (small - big) / (small + big) if reduce else (small / big if big > 0 else 0.0)
    # The angle is carried as hi + lo, lo the part of pi/4, pi/2, pi that float64 leaves out.
    hi, lo = _atan_small(z), 0.0
    hi, lo = (PI_4 + hi, PI_4_LO) if reduce else (hi, lo)
    hi, lo = (PI_2 - hi, PI_2_LO - lo) if ay > ax else (hi, lo)
    hi, lo = (PI - hi, PI_LO - lo) if _negative(x) else (hi, lo)
    angle = hi + lo
    angle = -angle if _negative(y) else angle
    return angle if (x == x and y == y) else x + y


@njit(cache=True, error_model="numpy", inline="always")
def asin(x):
    """arcsin x for x in [-1, 1] (callers clip), as atan2(x, sqrt((1 - x)(1 + x)))."""
    return atan2(x, math.sqrt((1.0 - x) * (1.0 + x)))
