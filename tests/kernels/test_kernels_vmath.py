"""The vectorisable exp, atan2 and asin of the compiled kernels against libm: their ulp error
over 10^6 arguments each, their special values, and that a loop calling them is vectorised."""

import math
import re

import numpy as np
import pytest

numba = pytest.importorskip("numba")
from auv_formation_env.kernels import vmath  # noqa: E402

njit = numba.njit
#: The bounds the module docstring states (ulp against libm).
BOUND = {"exp": 1, "atan2": 2, "asin": 3}


@njit(error_model="numpy")
def _fill(kind, y, x, ours, libm):
    for k in range(x.shape[0]):
        if kind == 0:
            ours[k], libm[k] = vmath.exp(x[k]), math.exp(x[k])
        elif kind == 1:
            ours[k], libm[k] = vmath.atan2(y[k], x[k]), math.atan2(y[k], x[k])
        else:
            ours[k], libm[k] = vmath.asin(x[k]), math.asin(x[k])


def evaluate(kind, y, x):
    """Ours and libm's, for exp (kind 0, of x), atan2 (1, of y and x) or asin (2, of x)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ours, libm = np.empty_like(x), np.empty_like(x)
    _fill(kind, y, x, ours, libm)
    return ours, libm


def ulp_error(kind, y, x):
    ours, libm = evaluate(kind, y, x)
    assert np.array_equal(np.isfinite(ours), np.isfinite(libm))
    normal = np.abs(libm) >= np.finfo(float).tiny  # subnormal results: judged absolutely below
    assert np.all(np.abs(ours - libm)[~normal] <= 2 * np.finfo(float).smallest_subnormal)
    return (np.abs(ours - libm)[normal] / np.spacing(np.abs(libm[normal]))).max()


def test_exp_within_1_ulp_over_its_whole_range():
    rng = np.random.default_rng(0)
    x = np.concatenate((rng.uniform(-745, 709.7, 500_000), rng.uniform(-10, 1, 500_000),
                        [0.0, -0.0, 1e-300, -1e-300, 709.78, -744.4, -708.4]))
    assert ulp_error(0, x, x) <= BOUND["exp"]


def test_atan2_within_3_ulp_in_every_quadrant_and_scale():
    rng = np.random.default_rng(1)
    n = 1_000_000
    y = rng.normal(size=n) * 10.0 ** rng.uniform(-12, 4, n)
    x = rng.normal(size=n) * 10.0 ** rng.uniform(-12, 4, n)
    x[:1000] = y[:1000] * rng.choice([-1.0, 1.0], 1000)  # |x| = |y|, the reduction's edge
    x[1000:2000] = y[1000:2000] / np.tan(np.pi / 8)  # t = tan(pi / 8), its other edge
    assert ulp_error(1, y, x) <= BOUND["atan2"]
    # ratios around tan(pi/8), where the reduction switches, densely
    x = rng.uniform(-2, 2, 5_000_000)
    assert ulp_error(1, rng.uniform(0.35, 0.6, x.size) * x, x) <= BOUND["atan2"]


def test_asin_within_3_ulp_up_to_the_ends():
    rng = np.random.default_rng(2)
    x = np.concatenate((rng.uniform(-1, 1, 900_000),
                        1 - 10.0 ** rng.uniform(-16, -1, 50_000),
                        rng.uniform(-1e-8, 1e-8, 50_000), [1.0, -1.0, 0.0, -0.0]))
    assert ulp_error(2, x, x) <= BOUND["asin"]
    x = rng.uniform(0.35, 0.6, 10_000_000)  # where a review found 4 ulp (2 in 10^7)
    assert ulp_error(2, x, x) <= BOUND["asin"]


def test_special_values_follow_c99():
    values = (0.0, -0.0, 1.0, -1.0, 1e-310, -1e-310)
    for y in values:
        for x in values:
            (ours,), (libm,) = evaluate(1, [y], [x])
            assert ours == libm and math.copysign(1, ours) == math.copysign(1, libm)
    ours, _ = evaluate(0, [0.0] * 3, [np.nan, np.inf, -np.inf])
    assert np.isnan(ours[0]) and ours[1] == np.inf and ours[2] == 0.0
    assert np.isnan(evaluate(1, [np.nan, 1.0], [1.0, np.nan])[0]).all()
    assert np.isnan(evaluate(2, [np.nan], [np.nan])[0]).all()


def test_the_6dof_lane_loops_are_vectorised():
    """The lane loops of the 6-DoF kernel compile to packed double arithmetic, counted in their
    assembly (compiled afresh from their Python source, not loaded from the cache). Measured on
    the AVX-512 development machine: 829, 219 and 109 packed operations; with every loop of the
    derivative kept scalar (an early exit in each), LLVM still packs 256 within one lane, so
    the bounds are half the measured counts."""
    from auv_formation_env.kernels import torpedo_derivative, torpedo_step

    size = torpedo_step.STEP_ROWS * torpedo_derivative.CHUNK
    rows = np.random.default_rng(0).uniform(0.1, 1.0, size)
    c = np.ones(len(torpedo_derivative.FIELDS))
    settings, gains = np.ones(6), np.ones(len(torpedo_step.GAINS))
    calls = {
        "derivative_lanes": (torpedo_derivative.derivative_lanes,
                             (rows, 32, c, np.eye(6), np.eye(6), np.zeros(3)), 414),
        "_autopilot": (torpedo_step._autopilot, (rows, 32, c, settings, gains), 109),
        "_outputs_lanes": (torpedo_step._outputs_lanes, (rows, 32), 54),
    }
    for name, (kernel, args, least) in calls.items():
        fresh = njit(error_model="numpy")(kernel.py_func)
        fresh(*args)
        assembly = next(iter(fresh.inspect_asm().values()))
        packed = re.findall(r"\bv?(?:mul|add|sub|div)pd\s", assembly)
        assert len(packed) >= least, (name, len(packed))
