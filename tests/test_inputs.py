"""Bad and edge inputs: bounded sizes, one-line errors, nothing damaged; separations by k-d tree.

Each bad input is checked the way a user meets it: the command line in process, its stderr one
line naming the field, exit status 2, and no file in the working folder changed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from bad_input_cases import CASES, PREAMBLE, Case

from auv_formation_env.app.cli import main
from auv_formation_env.task.reward import PAIRWISE_LIMIT, nearest_distance
from auv_formation_env.task.scenario import CHANNEL_MEMORY_LIMIT, channel_ticks, get_scenario

# --- nearest_distance: the batched k-d tree against brute force ---------------------------


def brute_nearest(positions: np.ndarray) -> np.ndarray:
    """Every pair, world by world: the reference the tree must equal bit for bit."""
    out = np.empty(positions.shape[:2])
    for b, world in enumerate(positions):
        diff = world[:, None, :] - world[None, :, :]
        dist = np.sqrt(np.sum(diff * diff, axis=-1))
        np.fill_diagonal(dist, np.inf)
        out[b] = dist.min(axis=1)
    return out


def lonely_corner_layout() -> np.ndarray:
    """Two worlds of 67 vehicles: world 0 has one vehicle far from three clusters of 22.

    Found by a search against the old code (worlds shifted apart along x by 4 x extent), which
    gave 174.37 m for vehicle 0 of world 0, whose true nearest neighbour is 185.67 m away: a
    vehicle of world 1 came nearer.
    """
    sites = np.array([[[87, 78, 76], [3, -90, 62], [82, -7, -89], [-82, 75, -1]],
                      [[-65, 57, 90], [12, -20, -2], [-23, -26, 27], [72, -9, -12]]], float)
    counts = [1, 22, 22, 22]
    return np.stack([np.repeat(sites[w], counts, axis=0) for w in range(2)])


def test_nearest_distance_lonely_vehicle_is_not_captured_by_the_next_world():
    positions = lonely_corner_layout()
    assert positions.shape[1] > PAIRWISE_LIMIT  # the tree path
    got = nearest_distance(positions)
    assert got[0, 0] == pytest.approx(185.674446, abs=1e-6)
    np.testing.assert_array_equal(got, brute_nearest(positions))


def adversarial_batch(rng: np.random.Generator, batch: int, n: int) -> np.ndarray:
    """Worlds of very different sizes, each a few tight clusters plus lone vehicles at the
    corners of its box (the farthest a nearest neighbour can be), some exactly coincident."""
    worlds = []
    for _ in range(batch):
        scale = 10.0 ** rng.uniform(-1, 4)
        corners = rng.choice([-1.0, 1.0], size=(rng.integers(1, 6), 3)) * scale
        clusters = rng.uniform(-scale, scale, size=(rng.integers(1, 4), 3))
        sites = np.concatenate((corners, clusters))
        world = sites[rng.integers(len(corners), len(sites), size=n)]
        world = world + rng.normal(scale=1e-3 * scale, size=world.shape)
        world[: len(corners)] = corners
        world[-1] = world[-2]  # a coincident pair: nearest distance exactly 0
        worlds.append(rng.permutation(world))
    return np.stack(worlds) + rng.uniform(-1e5, 1e5, size=(batch, 1, 3))


@pytest.mark.parametrize("seed", range(6))
def test_nearest_distance_equals_brute_force_on_adversarial_layouts(seed):
    rng = np.random.default_rng(seed)
    positions = adversarial_batch(rng, batch=int(rng.integers(2, 6)), n=70 + 13 * seed)
    np.testing.assert_array_equal(nearest_distance(positions), brute_nearest(positions))


def test_nearest_distance_of_a_world_does_not_depend_on_the_batch():
    rng = np.random.default_rng(7)
    positions = adversarial_batch(rng, batch=5, n=90)
    together = nearest_distance(positions)
    order = rng.permutation(5)
    shuffled = nearest_distance(positions[order])
    for b in range(5):
        alone = nearest_distance(positions[b : b + 1])[0]
        np.testing.assert_array_equal(together[b], alone)  # bit for bit
        np.testing.assert_array_equal(shuffled[np.flatnonzero(order == b)[0]], alone)


# --- the bad-input catalogue: command lines, one line each, exit status 2, nothing changed -----



CATALOGUE = Path(__file__).resolve().parent.parent / "docs" / "bad-inputs.md"


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (hidden temporary files included) with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def write_files(case: Case, root: Path) -> None:
    for name, content in case.files:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            (root / name).write_bytes(content)
        else:
            (root / name).write_text(content)


class WorkStarted(Exception):
    """Raised by the guards below: the command began its work before refusing the input."""


def _refuse_work(*args, **kwargs):
    raise WorkStarted("the command started its work before refusing the input")


def guard_work(monkeypatch) -> None:
    """Replace the first step of each command's real work with :class:`WorkStarted`, so a check
    that regresses fails the test at once instead of running (or allocating) for real."""
    import auv_formation_env.app.reproduce as reproduce
    import auv_formation_env.comms.generators as generators
    import auv_formation_env.dynamics.maneuver as maneuver
    import auv_formation_env.environment as environment

    monkeypatch.setattr(environment, "AUVFormationEnv", _refuse_work)
    monkeypatch.setattr(maneuver, "rk4_step", _refuse_work)
    monkeypatch.setattr(generators, "Topology", _refuse_work)
    monkeypatch.setattr(reproduce, "reproduce", _refuse_work)


def run_case(case: Case, root: Path, capsys, monkeypatch) -> tuple[int, str, str]:
    """Run the command in process from ``root``, its work guarded; exit status, stdout, stderr."""
    guard_work(monkeypatch)
    monkeypatch.chdir(root)
    capsys.readouterr()
    saved = {name: os.environ.get(name) for name, _ in case.env}
    os.environ.update(case.env)
    try:
        code = main(list(case.argv))
    finally:  # the catalogue runs every case in one test: nothing may leak into the next
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", CASES, ids=[c.what for c in CASES])
def test_bad_input_is_one_line_exit_2_and_changes_nothing(case, tmp_path, capsys, monkeypatch):
    write_files(case, tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run_case(case, tmp_path, capsys, monkeypatch)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert case.expect in err, err
    assert snapshot(tmp_path) == before


def catalogue_text(tmp_root: Path, capsys, monkeypatch) -> str:
    """docs/bad-inputs.md, from the messages the command line gives now."""
    lines = [*PREAMBLE.splitlines(), "| input | command | message |", "|---|---|---|"]
    for k, case in enumerate(CASES):
        root = tmp_root / f"case{k}"
        root.mkdir()
        write_files(case, root)
        code, _, err = run_case(case, root, capsys, monkeypatch)
        assert code == 2, case
        message = err.strip().replace("|", "\\|")
        command = " ".join(("auv-formation", *case.argv))
        given = "".join(f" (with `{name}` present)" for name, _ in case.files) + "".join(
            f" (with `{name}={value}`)" for name, value in case.env)
        lines.append(f"| {case.what}{given} | `{command}` | `{message}` |")
    return "\n".join(lines) + "\n"


def test_the_catalogue_shows_the_current_messages(tmp_path, capsys, monkeypatch):
    text = catalogue_text(tmp_path, capsys, monkeypatch)
    if os.environ.get("AUV_FORMATION_WRITE_CATALOGUE") == "1":
        CATALOGUE.write_text(text)
    assert CATALOGUE.read_text() == text


# --- the same bounds through the API ------------------------------------------------------



def test_a_delay_longer_than_the_episode_costs_only_the_episode():
    # 1e7 s at dt 0.05 s would be 2e8 ticks; the episode has 1200 steps, so H = 1201.
    s = get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": 1e7})
    assert channel_ticks(s) == 1201
    # Independent count: 5 nodes x 9 float64 of history, 5 x 4 links x 2 int64 per tick.
    assert s.channel_bytes == 1201 * (5 * 9 * 8 + 20 * 8 * 2)
    short = get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": 1e5},
                         duration=1.0)
    assert channel_ticks(short) == 21  # 20 steps + 1, not the 903 MB of 2e6 ticks


def test_channel_memory_is_checked_against_the_bound_at_the_boundary():
    # paper-homogeneous: 680 bytes per tick, so H = 2 GiB // 680 ticks is the most that fits.
    most = CHANNEL_MEMORY_LIMIT // 680
    dt = 0.05
    fits = get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": (most - 1) * dt},
                        duration=2e5)
    assert fits.channel_bytes <= CHANNEL_MEMORY_LIMIT
    with pytest.raises(ValueError, match=r"^delay\.tau: got .* GiB per world; allowed: at most "
                                         r"2 GiB"):
        get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": (most + 1) * dt},
                     duration=2e5)


@pytest.mark.parametrize(("overrides", "field"), [
    ({"delay": {"kind": "uniform", "tau_min": 0.0, "tau_max": 1.8e5}}, "delay.tau_max"),
    ({"delay": {"kind": "per_link", "tau_min": 0.0, "tau_max": 1.8e5}}, "delay.tau_max"),
    ({"delay": {"kind": "acoustic", "max_range": 2.7e8}}, "delay.max_range"),
    ({"randomisation": {"delay_kinds": ["uniform"], "tau_range": [0.0, 1.8e5]}},
     "randomisation.tau_range"),
    ({"delay": {"kind": "constant", "tau": 1e7}}, "scenario.duration"),
])
def test_the_message_names_the_field_that_sets_the_history(overrides, field):
    with pytest.raises(ValueError, match=rf"^{field}: got .* GiB per world"):
        get_scenario("paper-homogeneous", duration=2e5, **overrides)


def test_randomisation_tau_range_counts_only_when_delays_are_drawn():
    s = get_scenario("paper-homogeneous", randomisation={"tau_range": [0.0, 1e6]})
    assert s.max_delay == 0.5
    drawn = get_scenario("paper-random-delay")
    assert drawn.max_delay == 1.5 and channel_ticks(drawn) == 31


def test_neighbour_slots_at_most_the_other_nodes():
    assert get_scenario("paper-homogeneous", neighbour_slots=4).neighbour_slots == 4
    for k in (5, 10**6):
        with pytest.raises(ValueError, match=rf"^scenario\.neighbour_slots: got {k}; allowed: "
                                             r"an integer in 1\.\.4"):
            get_scenario("paper-homogeneous", neighbour_slots=k)


@pytest.mark.parametrize(("overrides", "fragment"), [
    ({"n_followers": True}, "scenario.n_followers: got True"),
    ({"substeps": True}, "scenario.substeps: got True"),
    ({"neighbour_slots": True}, "scenario.neighbour_slots: got True"),
    ({"dt": True}, "scenario.dt: got True"),
    ({"initial_depth": False}, "initial_depth: got False"),
    ({"lambda_v": True}, "lambda_v: got True"),
    ({"nonlinear_gain": True}, "nonlinear_gain: got True"),
    ({"topology": {"kind": "knn", "k": True}}, "topology.k: got True"),
    ({"topology": {"clusters": False}}, "topology.clusters: got False"),
    ({"delay": {"kind": "constant", "tau": True}}, "delay.tau: got True"),
    ({"loss": {"kind": "bernoulli", "p": True}}, "loss.p: got True"),
    ({"rewards": {"collision": True}}, "rewards.collision: got True"),
    ({"n_followers": 4.0}, "scenario.n_followers: got 4.0"),
])
def test_bools_and_floats_are_not_integers(overrides, fragment):
    with pytest.raises(ValueError) as info:
        get_scenario("paper-homogeneous", **overrides)
    assert fragment in str(info.value) and "allowed:" in str(info.value)


def test_numpy_integers_are_integers():
    s = get_scenario("paper-homogeneous", n_followers=np.int64(4), substeps=np.int32(2))
    assert type(s.n_followers) is int and type(s.substeps) is int


def test_dt_larger_than_the_episode_is_refused():
    assert get_scenario("paper-homogeneous", dt=1.0, duration=1.0).max_steps == 1
    with pytest.raises(ValueError, match=r"^scenario\.dt: got 2 s with duration 1 s; allowed: "
                                         r"dt <= duration"):
        get_scenario("paper-homogeneous", dt=2.0, duration=1.0)


def test_graph_generators_refuse_before_allocating():
    from auv_formation_env.comms import generators

    generators._check_n(generators.MAX_NODES, 3, "ring")  # the bound itself is allowed
    for build in (generators.line, generators.ring, generators.star, generators.complete):
        with pytest.raises(ValueError, match=r"100000 nodes; .* 74\.5 GiB each"):
            build(100_000)
    with pytest.raises(ValueError, match=r"^n: got True"):
        generators.ring(True)
    with pytest.raises(ValueError, match=r"^1 \+ clusters \* cluster_size: got 1000001 nodes"):
        generators.from_kind("hybrid", clusters=1000, cluster_size=1000)


def test_maneuver_and_step_test_bounds_through_the_api():
    from auv_formation_env.dynamics.maneuver import run_maneuver, step_response
    from auv_formation_env.dynamics.vehicles import get_vehicle

    spec = get_vehicle("remus100")
    with pytest.raises(ValueError, match=r"^current: got .*allowed: a finite current of speed "
                                         r"at most 5 m/s"):
        run_maneuver(spec, 1000, 0, 0, 10.0, 0.05, current_ned=(0.0, 0.0, float("nan")))
    for duration in (-1.0, 0.0, 0.01, 3601.0, float("inf")):
        with pytest.raises(ValueError, match=r"^duration: got .* s; allowed: 0\.05 to 3600 s"):
            step_response(spec, "yaw_rate", duration=duration)


def test_atomic_write_errors_name_the_given_path_and_leave_the_old_file(tmp_path, monkeypatch):
    import os

    from auv_formation_env.util import atomic

    target = tmp_path / "out.csv"
    target.write_text("old\n")

    def full_disk(src, dst):
        raise OSError(28, "No space left on device", str(src))

    monkeypatch.setattr(atomic.os, "replace", full_disk)
    with pytest.raises(OSError) as info:
        atomic.atomic_write_text(target, "new\n")
    assert str(info.value) == f"cannot write {target}: No space left on device"
    assert ".tmp" not in str(info.value)
    assert target.read_text() == "old\n"
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]  # the temporary file is gone
    monkeypatch.undo()
    (tmp_path / "folder").mkdir()
    with pytest.raises(OSError, match=r"cannot write .*folder: it is a directory$"):
        atomic.atomic_write_text(tmp_path / "folder", "x")


def test_overwrite_replaces_an_earlier_output(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.csv").write_text("stale\n")
    assert main(["maneuver", "--duration", "1", "--csv", "m.csv", "--overwrite"]) == 0
    capsys.readouterr()
    header = (tmp_path / "m.csv").read_text().splitlines()[0]
    assert header.startswith("t,x,y,z,phi") and len((tmp_path / "m.csv").read_text()) > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # no temporary file left


def test_an_unforeseen_memory_error_is_still_one_line(tmp_path, capsys, monkeypatch):
    import auv_formation_env.comms.generators as generators

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(generators, "Topology", exhausted)
    monkeypatch.chdir(tmp_path)
    assert main(["topology", "--kind", "ring"]) == 2
    err = capsys.readouterr().err
    assert err == ("auv-formation: error: out of memory; allowed: smaller sizes (see "
                   "docs/bad-inputs.md for the bounds)\n")
