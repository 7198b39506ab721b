"""The 6-DoF model against an independent implementation, physics it must respect, and the
published REMUS 100 figures."""

import dataclasses

import numpy as np
import pytest

from auv_formation_env.dynamics import cross_flow as cf
from auv_formation_env.dynamics import fossen6dof as f
from auv_formation_env.dynamics.frames import quaternion_from_euler
from auv_formation_env.dynamics.integrate import rk4_step
from auv_formation_env.dynamics.maneuver import run_maneuver
from auv_formation_env.dynamics.vehicles import (
    REMUS100,
    REMUS600_SCALED,
    TorpedoSpec,
    derive_coefficients,
    get_vehicle,
)

from conftest import read_only
from reference_fossen import (
    REMUS100_HANDBOOK,
    handbook_inputs,
    reference_derivative,
    reference_turn,
)

S = f.STATE


def random_state(rng, n):
    state = np.zeros((n, S.size))
    state[:, S.slice("position")] = rng.normal(size=(n, 3))
    euler = rng.uniform([-0.5, -1.2, -3], [0.5, 1.2, 3], size=(n, 3))
    state[:, S.slice("quaternion")] = quaternion_from_euler(*euler.T)
    state[:, S.slice("linear_velocity")] = rng.normal([1.5, 0, 0], [1.0, 0.3, 0.3], size=(n, 3))
    state[:, S.slice("angular_velocity")] = rng.normal(0, 0.3, size=(n, 3))
    state[:, S.slice("actuators")] = rng.uniform([-0.3, -0.3, -200], [0.3, 0.3, 1600], (n, 3))
    return state


def simulate(state, command, params, duration, dt=0.05):
    for _ in range(round(duration / dt)):
        state = rk4_step(f.derivative, state, command, params, dt, 1, f.normalise)
    return state


def test_the_remus100_spec_holds_the_handbook_inputs():
    """The reference takes its REMUS 100 inputs from the handbook, not from the spec."""
    inputs = handbook_inputs(REMUS100)
    assert inputs.keys() == REMUS100_HANDBOOK.keys()
    for key, value in REMUS100_HANDBOOK.items():
        np.testing.assert_allclose(inputs[key], value, rtol=1e-12, err_msg=key)


@pytest.mark.parametrize("spec", [REMUS100, REMUS600_SCALED], ids=lambda s: s.name)
@pytest.mark.parametrize("current", [(0, 0, 0), (0.4, -0.3, 0.1)])
@pytest.mark.parametrize("crossflow", ["exact", "strips"])
def test_derivative_matches_the_matrix_form(spec, current, crossflow, rng):
    n = 40
    spec = dataclasses.replace(spec, crossflow=crossflow)
    inputs = REMUS100_HANDBOOK if spec.name == "remus100" else handbook_inputs(spec)
    states = random_state(rng, n)
    states[:5, S.index("v")] = 0.0  # include pure-surge and near-crossing cases
    states[:5, S.index("r")] = 1e-3
    commands = rng.uniform([-0.5, -0.5, -300], [0.5, 0.5, 2000], size=(n, 3))
    params = f.Fossen6DofParams.from_specs([spec] * n, current=current)
    batched = f.derivative(read_only(states[None]), read_only(commands[None]), params)[0]
    for i in range(n):
        expected = reference_derivative(inputs, states[i], commands[i], np.array(current, float),
                                        crossflow=crossflow)
        np.testing.assert_allclose(batched[i], expected, rtol=1e-5, atol=1e-6)


def test_a_mixed_crossflow_fleet_equals_its_members(rng):
    specs = [dataclasses.replace(REMUS100, crossflow=c) for c in ("exact", "strips", "exact")]
    states = random_state(rng, 3)[None]
    commands = rng.uniform([-0.3, -0.3, 0], [0.3, 0.3, 1500], size=(1, 3, 3))
    mixed = f.derivative(states, commands, f.Fossen6DofParams.from_specs(specs))
    for i, spec in enumerate(specs):
        one = f.derivative(states[:, i:i + 1], commands[:, i:i + 1],
                           f.Fossen6DofParams.from_specs([spec]))
        np.testing.assert_allclose(mixed[0, i], one[0, 0], rtol=1e-13, atol=1e-13)


def test_strip_sum_is_fossens_21_nodes():
    """Pure sway: 21/20 of the integral; pure yaw rate: sum |x_k|^3 dx against L^4 / 32."""
    length = np.array([1.6])
    f_sway, _ = cf.cross_flow_strips(np.array([0.3]), np.array([0.0]), length)
    assert float(f_sway[0]) == pytest.approx(21 / 20 * 0.3**2 * 1.6, rel=1e-12)
    _, n_yaw = cf.cross_flow_strips(np.array([0.0]), np.array([0.5]), length)
    nodes = 1.6 * (np.arange(21) / 20 - 0.5)
    assert float(n_yaw[0]) == pytest.approx(0.25 * 0.08 * np.sum(np.abs(nodes) ** 3), rel=1e-12)
    _, n_exact = cf.cross_flow_integrals(np.array([0.0]), np.array([0.5]), length)
    assert float(n_yaw[0] / np.ravel(n_exact)[0]) == pytest.approx(1.21, abs=0.001)


def test_crossflow_is_validated():
    with pytest.raises(ValueError, match=r"crossflow.*'simpson'.*exact, strips"):
        dataclasses.replace(REMUS100, crossflow="simpson")


#: Golden manoeuvres of the REMUS 100 from the independent reference (reference_turn, RK4,
#: dt = 0.05 s, 120 s from rest; test_golden_values_are_the_references below re-derives two):
#: (rpm, rudder deg, stern deg, crossflow) -> (yaw rate deg/s, turning radius m, dive m/s).
GOLDEN = {
    (1525, 15, 0, "exact"): (8.3416, 17.169, 0.0378),
    (1525, 15, 0, "strips"): (7.7671, 18.461, 0.0335),
    (1525, 0, 5, "exact"): (0.0, None, 0.8818),
}
#: Fossen's remus100 file at 1525 rpm and 15 deg rudder (its own Euler integration): 18.5 m,
#: 7.77 deg/s (issue #12, item 5).
FOSSEN_FILE_TURN = (7.77, 18.5)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(GOLDEN), ids=str)
def test_manoeuvres_match_the_golden_values(case):
    """1 % tolerance, so a 5 % change in turning radius, yaw rate or dive rate fails."""
    rpm, rudder, stern, crossflow = case
    yaw, radius, dive = GOLDEN[case]
    m = run_maneuver(dataclasses.replace(REMUS100, crossflow=crossflow), rpm, rudder, stern,
                     120.0, 0.05).metrics
    assert m["steady_yaw_rate"] == pytest.approx(yaw, rel=0.01, abs=1e-6)
    assert m["steady_dive_rate"] == pytest.approx(dive, rel=0.01)
    if radius is not None:
        assert m["turning_radius"] == pytest.approx(radius, rel=0.01)


def test_strips_match_fossens_file_within_3_percent():
    m = run_maneuver(dataclasses.replace(REMUS100, crossflow="strips"), 1525, 15, 0, 120.0,
                     0.05).metrics
    assert m["steady_yaw_rate"] == pytest.approx(FOSSEN_FILE_TURN[0], rel=0.03)
    assert m["turning_radius"] == pytest.approx(FOSSEN_FILE_TURN[1], rel=0.03)
    assert m["steady_roll"] > 2.0  # positive yaw rate (to starboard), heel to starboard: inward


@pytest.mark.parametrize("case", [(1525, 15, 0, "strips"), (1525, 0, 5, "exact")], ids=str)
def test_golden_values_are_the_references(case):
    """The golden figures are the reference's own (Fossen's file has no vertical cross-flow; with
    it dropped the strips turn is the same to 0.01 %)."""
    rpm, rudder, stern, crossflow = case
    yaw, _, dive = GOLDEN[case]
    dt = 0.05
    states = reference_turn(REMUS100_HANDBOOK, rpm, rudder, stern, 120.0, dt, crossflow=crossflow)
    tail = slice(int(0.9 * len(states)), None)
    assert np.degrees(np.mean(states[tail, S.index("r")])) == pytest.approx(yaw, rel=2e-4,
                                                                            abs=1e-9)
    zdot = np.diff(states[:, S.index("z")]) / dt
    assert np.mean(zdot[int(0.9 * len(zdot)):]) == pytest.approx(dive, rel=2e-3)


def test_cross_flow_integrals_match_quadrature(rng):
    from scipy.integrate import quad

    length = 1.6
    for v, r in [*list(rng.normal(0, 1, size=(20, 2))), (0.0, 0.0), (0.3, 0.0), (0.0, 0.5)]:
        fx, nx = cf.cross_flow_integrals(np.array(v), np.array(r), length)
        s = lambda x, v=v, r=r: abs(v + x * r) * (v + x * r)  # noqa: E731
        f_ref = quad(s, -length / 2, length / 2, points=[-v / r] if r else None)[0]
        n_ref = quad(lambda x, s=s: x * s(x), -length / 2, length / 2,
                     points=[-v / r] if r else None)[0]
        assert float(fx) == pytest.approx(f_ref, rel=1e-9, abs=1e-12)
        assert float(nx) == pytest.approx(n_ref, rel=1e-9, abs=1e-12)


def test_neutral_vehicle_at_rest_stays_at_rest():
    params = f.Fossen6DofParams.from_specs([REMUS100, REMUS600_SCALED])
    start = f.initial_state((1, 2), position=(3.0, -2.0, 10.0))
    # 20 s: a net force of 1e-9 of the weight moves it by some 6e-8 m by then, 6e4 times the
    # tolerance (a longer run only integrates the same zero derivative further).
    end = simulate(start, np.zeros((1, 2, 3)), params, duration=20.0)
    np.testing.assert_allclose(end, start, atol=1e-12)


def test_quaternion_stays_unit_and_pitch_90_is_no_singularity():
    params = f.Fossen6DofParams.from_specs([REMUS100] * 3)
    start = f.initial_state((1, 3), euler=np.array([[0.0, np.pi / 2, 0.0], [0.2, -np.pi / 2, 1.0],
                                                     [0.0, 1.4, 0.0]]), surge=2.0, rpm=1200)
    state = start
    command = np.tile([0.2, -0.2, 1500.0], (1, 3, 1))
    for _ in range(600):
        state = rk4_step(f.derivative, state, command, params, 0.05, 1, f.normalise)
        assert np.all(np.isfinite(state))
    norms = np.linalg.norm(state[..., S.slice("quaternion")], axis=-1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-12)


def test_sign_conventions():
    params = f.Fossen6DofParams.from_specs([REMUS100] * 2)
    start = f.initial_state((1, 2), surge=2.0, rpm=1200)
    command = np.array([[[np.radians(10), 0.0, 1200], [0.0, np.radians(5), 1200]]])
    end = simulate(start, command, params, 20.0)
    assert end[0, 0, S.index("r")] > 0  # positive rudder -> positive yaw rate
    euler = f.euler_angles(end)
    assert euler[0, 1, 1] < np.radians(-5)  # positive stern plane -> nose down
    assert end[0, 1, S.index("z")] > 3.0  # ... and it dives


def test_roll_oscillation_matches_the_linearisation():
    """Small roll at rest: the coupled sway-roll linearisation predicts the damped frequency."""
    c = derive_coefficients(REMUS100)
    m = c.mass_matrix[np.ix_([1, 3], [1, 3])]
    d = np.diag([c.linear_damping[1], c.linear_damping[3]])
    k = np.diag([0.0, c.weight * (c.cg[2] - c.cb[2])])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    eig = np.linalg.eigvals(a)
    omega_d = np.max(np.abs(eig.imag))

    params = f.Fossen6DofParams.from_specs([REMUS100])
    state = f.initial_state((1, 1), euler=(np.radians(2.0), 0.0, 0.0))
    dt, roll = 0.01, []
    for _ in range(600):  # 6 s: the first six zero crossings (2.5 periods) are within 3 s
        state = rk4_step(f.derivative, state, np.zeros((1, 1, 3)), params, dt, 1, f.normalise)
        roll.append(f.euler_angles(state)[0, 0, 0])
    roll = np.array(roll)
    crossings = np.nonzero(np.diff(np.sign(roll)) != 0)[0]
    assert len(crossings) >= 7
    t = dt * (crossings + 1 - roll[crossings + 1] / (roll[crossings + 1] - roll[crossings]))
    period = 2 * np.mean(np.diff(t[:6]))
    assert 2 * np.pi / period == pytest.approx(omega_d, rel=0.01)


@pytest.mark.slow
def test_drifts_with_the_current():
    """With the propeller stopped, the vehicle ends up moving with the water."""
    params = f.Fossen6DofParams.from_specs([REMUS100], current=(0.5, 0.2, 0.0))
    end = simulate(f.initial_state((1, 1)), np.zeros((1, 1, 3)), params, 400.0, dt=0.1)
    ned_velocity = f.derivative(end, np.zeros((1, 1, 3)), params)[0, 0, S.slice("position")]
    np.testing.assert_allclose(ned_velocity, [0.5, 0.2, 0.0], atol=0.02)


def test_batched_heterogeneous_fleet_equals_single_vehicles(rng):
    specs = [REMUS100, REMUS600_SCALED, REMUS600_SCALED, REMUS100]
    states = random_state(rng, 8).reshape(2, 4, S.size)
    commands = rng.uniform([-0.3, -0.3, 0], [0.3, 0.3, 1500], size=(2, 4, 3))
    params = f.Fossen6DofParams.from_specs(specs)
    batched = rk4_step(f.derivative, states, commands, params, 0.05, 2, f.normalise)
    for b in range(2):
        for i, spec in enumerate(specs):
            one = rk4_step(f.derivative, states[b:b + 1, i:i + 1], commands[b:b + 1, i:i + 1],
                           f.Fossen6DofParams.from_specs([spec]), 0.05, 2, f.normalise)
            np.testing.assert_allclose(batched[b, i], one[0, 0], rtol=1e-12, atol=1e-12)


def test_any_memory_layout_gives_the_same_result(rng):
    params = f.Fossen6DofParams.from_specs([REMUS100] * 6)
    states = random_state(rng, 6)[None]
    command = np.tile([0.1, 0.0, 1000.0], (1, 6, 1))
    a = f.derivative(np.ascontiguousarray(states), command, params)
    b = f.derivative(f.component_major(states), command, params)
    np.testing.assert_array_equal(a, b)


def test_actuators_saturate():
    params = f.Fossen6DofParams.from_specs([REMUS100])
    end = simulate(f.initial_state((1, 1)), np.array([[[1.0, -1.0, 5000.0]]]), params, 10.0)
    assert end[0, 0, S.index("rudder")] == pytest.approx(np.radians(15), abs=1e-9)
    assert end[0, 0, S.index("stern")] == pytest.approx(-np.radians(15), abs=1e-9)
    assert end[0, 0, S.index("rpm")] <= 1525.0 + 1e-9


def test_a_nan_command_is_an_error_not_a_nan_state():
    params = f.Fossen6DofParams.from_specs([REMUS100, REMUS100])
    command = np.array([[[0.0, 0.0, 1000.0], [np.nan, 0.0, 1000.0]]])
    with pytest.raises(FloatingPointError, match=r"\(0, 1\)"):
        rk4_step(f.derivative, f.initial_state((1, 2)), command, params, 0.05, 1, f.normalise)


def test_remus100_top_speed_matches_published_figure():
    """2.5 m/s at 1525 rpm (Allen, Vorus & Prestero, OCEANS 2000)."""
    params = f.Fossen6DofParams.from_specs([REMUS100])
    end = simulate(f.initial_state((1, 1)), np.array([[[0.0, 0.0, 1525.0]]]), params, 120.0)
    assert end[0, 0, S.index("u")] == pytest.approx(2.5, rel=0.03)


def test_spec_validation_names_the_field():
    with pytest.raises(ValueError, match="length"):
        TorpedoSpec(name="bad", description="", length=-1.0, diameter=0.2)
    with pytest.raises(ValueError, match="diameter"):
        TorpedoSpec(name="bad", description="", length=1.0, diameter=2.0)
    with pytest.raises(ValueError, match="remus100"):
        get_vehicle("nautilus")


def test_derived_mass_matches_the_handbook():
    c = derive_coefficients(REMUS100)
    # Displaced mass of the spheroid, 4/3 pi rho a b^2 (Fossen 2021, §8.4.2).
    assert c.mass == pytest.approx(4 / 3 * np.pi * 1026 * 0.8 * 0.095**2)
    assert c.weight == pytest.approx(c.buoyancy)
    np.testing.assert_allclose(c.mass_matrix, c.mass_matrix.T)
    assert np.all(np.linalg.eigvalsh(c.mass_matrix) > 0)


@pytest.mark.slow
def test_maneuver_cli_takes_the_crossflow(capsys):
    import json

    from auv_formation_env.app.cli import main

    runs = {}
    for crossflow in ("exact", "strips"):
        assert main(["maneuver", "--rudder", "15", "--duration", "100", "--dt", "0.05",
                     "--crossflow", crossflow, "--json"]) == 0
        runs[crossflow] = json.loads(capsys.readouterr().out)
        assert runs[crossflow]["crossflow"] == crossflow
    assert runs["strips"]["turning_radius"] == pytest.approx(18.46, rel=0.01)
    assert runs["exact"]["turning_radius"] == pytest.approx(17.17, rel=0.01)
    assert main(["maneuver", "--crossflow", "simpson"]) == 2
