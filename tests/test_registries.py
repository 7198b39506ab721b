"""The component registries: names, duplicates, Protocols, and the "add your own" examples."""

from __future__ import annotations

import re
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from auv_formation_env.app.policies import POLICIES, check_policy, resolve_policy
from auv_formation_env.baselines import Policy, PolicyFactory
from auv_formation_env.comms import delay as comms_delay
from auv_formation_env.comms import generators, switching
from auv_formation_env.core import fleet
from auv_formation_env.dynamics import models, vehicles
from auv_formation_env.registry import Registry
from auv_formation_env.task import formation, reference
from auv_formation_env.task.scenario import get_scenario, load_toml, save_toml

DOC = Path(__file__).resolve().parents[1] / "docs" / "reference" / "add-your-own.md"

REGISTRIES = {
    "delay": comms_delay.DELAYS, "loss": comms_delay.LOSSES, "graph": generators.KINDS,
    "shape": formation.SHAPES, "path": reference.KINDS, "model": models.MODELS,
    "fleet": fleet.FLEETS, "vehicle": vehicles.VEHICLES, "policy": POLICIES,
    "link process": switching.SWITCHING,
}


@pytest.mark.parametrize("kind", REGISTRIES)
def test_unknown_name_lists_the_registered_ones(kind):
    registry = REGISTRIES[kind]
    with pytest.raises(ValueError) as error:
        registry.get("no-such-name")
    message = str(error.value)
    assert "got 'no-such-name'" in message
    assert message.endswith("allowed: " + ", ".join(registry.names()))


@pytest.mark.parametrize("kind", REGISTRIES)
def test_a_taken_name_is_refused(kind):
    registry = REGISTRIES[kind]
    name = registry.names()[0]
    before = registry.get(name)
    with pytest.raises(ValueError, match=f"{re.escape(repr(name))} is registered already"):
        registry.register(name, object())
    assert registry.get(name) is before


def test_register_and_unregister():
    registry: Registry[int] = Registry("thing")
    registry.register("a", 1)
    assert registry.get("a") == 1 and "a" in registry and list(registry) == ["a"]
    registry.unregister("a")
    with pytest.raises(ValueError, match=r"thing: got 'a'; allowed: $"):
        registry.get("a")
    with pytest.raises(ValueError, match="a non-empty string"):
        registry.register("", 2)


@pytest.mark.parametrize("registry", [comms_delay.DELAYS, comms_delay.LOSSES])
def test_every_comms_model_satisfies_its_protocol(registry):
    for kind, cls in registry.items():
        model = cls()  # the defaults of the scenario sections
        assert isinstance(model, registry.protocol), kind
        assert model.kind == kind
        model.form()


def test_every_graph_shape_and_path_satisfies_its_protocol():
    rng = np.random.default_rng(0)
    for kind, generator in generators.KINDS.items():
        assert isinstance(generator, generators.GraphGenerator), kind
        n = 13 if kind == "hybrid" else 5
        topology, positions = generator(n, rng, k=2, p=0.6, comm_range=2000.0, area=1000.0,
                                        clusters=3, cluster_size=4, member_links="all",
                                        adjacency=generators.ring(n).adjacency)
        assert topology.n == n and len(positions) == n, kind
    for name, process in switching.SWITCHING.items():
        assert isinstance(process, switching.LinkProcess), name
        spec = get_scenario("switching-topology").topology
        plan = process(spec, generators.ring(5), lambda kind: generators.from_kind(kind)[0],
                       rng, 100, 0.1, np.arange(1, 5))
        assert plan.size > 0, name
    for name, shape in formation.SHAPES.items():
        assert isinstance(shape, formation.FormationShape), name
        assert shape(4, 5.0, 1.0).shape == (4, 3), name
    for kind, path in reference.KINDS.items():
        assert isinstance(path, reference.PathShape), kind
        ref = reference.ReferencePath(kind=kind, waypoints=((10.0, 0.0, 0.0),))
        assert all(np.shape(part) == (3,) for part in path(ref, 1.0)), kind


def test_every_vehicle_model_has_a_fleet_and_every_parameter_set_is_a_spec():
    assert set(models.MODELS) == set(fleet.FLEETS)
    for name, cls in fleet.FLEETS.items():
        assert issubclass(cls, fleet.Fleet), name
        level = models.MODELS.get(name).action_levels[0]
        assert fleet.make_fleet(get_scenario("paper-homogeneous", model=name,
                                             action_level=level), 1)
    for name, spec in vehicles.VEHICLES.items():
        assert isinstance(spec, vehicles.TorpedoSpec) and spec.name == name


def test_every_policy_factory_satisfies_its_protocol():
    scenario = get_scenario("paper-homogeneous")
    for name, factory in POLICIES.items():
        assert isinstance(factory, PolicyFactory), name
        if name.startswith("ppo"):
            continue  # trained models: the training tests load them
        policy = resolve_policy(name, 4, 2.0, scenario)
        assert isinstance(policy, Policy), name


def test_policy_names_are_checked_without_building(monkeypatch):
    built = []
    monkeypatch.setattr(fleet, "make_fleet", lambda *a: built.append(a))
    check_policy("ppo:/nowhere/model.zip")  # a name of the ppo:PATH family; nothing is read
    check_policy("paper-heterogeneous:symmetric")
    with pytest.raises(ValueError, match=r"policy: got 'ppo'; allowed: .*, ppo:PATH$"):
        check_policy("ppo")
    with pytest.raises(ValueError, match="no model at /nowhere"):
        resolve_policy("ppo:/nowhere", 4, 2.0)
    assert not built


def test_randomisation_draws_the_kinds_with_a_hook():
    assert comms_delay.drawable(comms_delay.DELAYS, "with_bound") == (
        "none", "constant", "uniform", "per_link")
    assert comms_delay.drawable(comms_delay.LOSSES, "with_mean") == (
        "bernoulli", "gilbert_elliott")
    with pytest.raises(ValueError, match=r"randomisation\.delay_kinds: got 'acoustic'; allowed: "
                                         r"none, constant, uniform, per_link"):
        get_scenario("paper-homogeneous", randomisation={"delay_kinds": ["acoustic"]})


def test_delay_and_loss_sections_are_the_registered_models(tmp_path):
    s = get_scenario("paper-homogeneous", delay={"kind": "uniform", "tau_max": 0.8},
                     loss={"kind": "bernoulli", "p": 0.1})
    assert s.delay == comms_delay.UniformDelay(0.0, 0.8)
    assert s.loss == comms_delay.BernoulliLoss(0.1)
    save_toml(s, tmp_path / "s.toml")
    text = (tmp_path / "s.toml").read_text()
    assert "[delay]\nkind = \"uniform\"\ntau_min = 0.0\ntau_max = 0.8\n" in text
    assert load_toml(tmp_path / "s.toml") == s
    # A change of kind starts from the new kind's defaults.
    assert s.with_overrides(delay={"kind": "constant"}).delay == comms_delay.ConstantDelay(0.5)
    with pytest.raises(ValueError, match=r"delay: got 'x'; allowed: a table of keys"):
        get_scenario("paper-homogeneous", delay="x")
    with pytest.raises(ValueError, match=r"scenario\.loss: got 'x'; allowed: a registered"):
        replace(s, loss="x")


def test_old_wide_delay_and_loss_tables_still_load(tmp_path):
    """Files written before the sections were the models list every kind's keys."""
    path = tmp_path / "old.toml"
    path.write_text('[delay]\nkind = "constant"\ntau = 0.3\ntau_min = 0.0\ntau_max = 1.0\n'
                    'sound_speed = 1500.0\nmessage_bits = 256.0\nbit_rate = 5400.0\n'
                    'processing = 0.05\nmax_range = 3000.0\n'
                    '[loss]\nkind = "bernoulli"\np = 0.2\np_good_to_bad = 0.05\n'
                    'p_bad_to_good = 0.3\nloss_good = 0.0\nloss_bad = 1.0\n')
    s = load_toml(path)
    assert s.delay == comms_delay.ConstantDelay(0.3) and s.loss == comms_delay.BernoulliLoss(0.2)
    path.write_text('[delay]\nkind = "constant"\ntau = 0.3\ntau_max = 2.0\n')
    with pytest.raises(ValueError, match="delay.tau_max: got 2.0 with kind 'constant'; allowed: "
                                         r"the keys of kind 'constant' \(tau\)"):
        load_toml(path)
    path.write_text('[delay]\nkind = "constant"\ntaus = 0.3\n')
    with pytest.raises(ValueError, match="delay: unknown key taus; allowed: "):
        load_toml(path)


def _doc_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_add_your_own_examples_run_as_written(tmp_path, monkeypatch):
    """Each example of docs/reference/add-your-own.md, in order, in one namespace."""
    monkeypatch.chdir(tmp_path)
    blocks = _doc_blocks()
    assert len(blocks) == 4
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, str(DOC), "exec"), namespace)
        csv = namespace["csv"].read_text().splitlines()
        assert len(csv) == 2 and "match-reference" in csv[1]
        assert namespace["env"].scenario.vehicle.vehicles == ("remus100-long", "remus100")
        assert all(np.all(np.isfinite(o)) for o in namespace["observations"].values())
    finally:
        for registry, name in ((comms_delay.DELAYS, "modem_slot"),
                               (POLICIES, "match-reference"),
                               (vehicles.VEHICLES, "remus100-long")):
            if name in registry:
                registry.unregister(name)


def test_the_add_your_own_toml_example_loads(tmp_path):
    (block,) = re.findall(r"```toml\n(.*?)```", DOC.read_text(), flags=re.S)
    (tmp_path / "s.toml").write_text(block)
    s = load_toml(tmp_path / "s.toml")
    assert s.vehicle == get_scenario("paper-heterogeneous").vehicle
    assert s.delay == comms_delay.ConstantDelay(0.5)


def test_fields_of_a_registered_delay_are_its_toml_keys():
    keys = {f.name for f in fields(comms_delay.AcousticDelay)}
    assert keys == {"sound_speed", "message_bits", "bit_rate", "processing", "max_range"}


SHIPPED_TOML = sorted((DOC.parents[1] / "learned").glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED_TOML, ids=lambda p: p.name)
def test_the_shipped_old_form_toml_files_load_into_the_sections(path):
    """docs/learned/*.toml predate the sections: wide [delay]/[loss] tables, flat model keys."""
    text = path.read_text()
    assert "lambda_v = " in text and "sound_speed = " in text  # the old form
    s = load_toml(path)
    assert isinstance(s.vehicle, models.KinematicParameters)
    assert isinstance(s.delay, comms_delay.DELAYS.get(s.delay.kind))


def test_old_flat_model_keys_move_into_the_vehicle_section(tmp_path):
    s = get_scenario("paper-homogeneous", model="delayed_nonlinear",
                     linear_damping=[0.04, 0.06, 0.08, 0.10], state_delay=0.05)
    assert s.vehicle == models.DelayedNonlinearParameters(
        linear_damping=(0.04, 0.06, 0.08, 0.10), state_delay=(0.05,))
    assert get_scenario("paper-heterogeneous", model="kinematic").vehicle == \
        models.KinematicParameters()  # another model starts from its own defaults
    save_toml(s, tmp_path / "s.toml")
    text = (tmp_path / "s.toml").read_text()
    assert "[vehicle]\nlinear_damping = [" in text and "\nlambda_v" not in text
    assert load_toml(tmp_path / "s.toml") == s
    # Another model's key at its old default is what older files held; any other value is not.
    assert get_scenario("paper-homogeneous", lambda_v=[1.0], vehicles=["remus100"]) == \
        get_scenario("paper-homogeneous")
    with pytest.raises(ValueError, match=r"^state_delay: got 0\.2 with model 'kinematic'; "
                                         r"allowed: the parameters of model 'kinematic' "
                                         r"\(lambda_v, .*belongs to model 'delayed_nonlinear'$"):
        get_scenario("paper-homogeneous", state_delay=0.2)
    with pytest.raises(ValueError, match=r"scenario\.vehicle: got KinematicParameters.*with "
                                         r"model 'fossen6dof'"):
        replace(get_scenario("paper-homogeneous"), model="fossen6dof")


def test_a_manifest_recorded_in_the_old_form_still_matches():
    """--resume compares recorded scenarios in today's form (older manifests have flat keys)."""
    import json

    import tomllib

    from auv_formation_env.app.evaluation.store import _current_form
    from auv_formation_env.task.scenario import scenario_to_dict

    path = SHIPPED_TOML[0]
    recorded = tomllib.loads(path.read_text())
    given = json.loads(json.dumps(scenario_to_dict(load_toml(path))))
    assert recorded != given and _current_form(recorded) == given
    assert _current_form({"model": "nope"}) == {"model": "nope"}  # kept as recorded


def test_a_registered_delay_without_max_range_over_the_channel_limit_names_its_field():
    """Issue 22's bug: a user's delay model with no ``max_range`` field, past the channel's
    memory limit, raised AttributeError from an if-chain over the built-in kinds; the refusal
    now reads the model's own bound and names its field."""
    from dataclasses import dataclass

    from auv_formation_env.comms.delay import DelayForm

    @dataclass(frozen=True)
    class LongFixedDelay:
        tau: float = 5000.0  # s
        kind = "long_fixed"

        @property
        def max_delay(self) -> float:
            return self.tau

        def form(self) -> DelayForm:
            return DelayForm(fixed=self.tau)

    comms_delay.register_delay(LongFixedDelay)
    try:
        with pytest.raises(ValueError, match=r"^delay\.tau: got 5000 s: .* GiB per world"):
            get_scenario("paper-homogeneous", delay={"kind": "long_fixed"}, duration=40000.0,
                         n_followers=200, topology={"kind": "complete"}, neighbour_slots=199)
    finally:
        comms_delay.DELAYS.unregister("long_fixed")
