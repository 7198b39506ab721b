"""The training environments of ``train/ppo.py`` from its arguments: the scenario overrides of
each part (team size, formation shape, randomised conditions, reward version, control period),
the parts joined into one VecEnv, the delay curriculum, and the arguments' checks.

``args`` is ``train/ppo.py``'s ``Args`` (any object with its fields).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from ..task.formation import SHAPES
from ..task.scenario import get_scenario
from ..task.versions import LEARNABLE_REWARDS, VERSIONS, versioned

#: ``--shapes`` names: the registered formation shapes, ``all`` (every one of them) and
#: ``random`` (offsets drawn per part: each follower uniform in a box of +-2 spacings, at least
#: one spacing from the others and from the leader).
RANDOM_SHAPE = "random"


def shape_names(text: str) -> list[str]:
    """The shapes of ``--shapes`` (comma-separated; empty: the scenario's own)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if "all" in names:
        names = [n for n in names if n != "all"] + [n for n in SHAPES.names() if n not in names]
    return names


def random_offsets(n: int, spacing: float, rng: np.random.Generator) -> list[list[float]]:
    """``n`` (ahead, starboard, down) offsets, uniform in +-2 spacings horizontally and +-0.5
    spacing in depth, each at least one spacing from the others and from the leader."""
    chosen: list[np.ndarray] = []
    while len(chosen) < n:
        p = rng.uniform([-2, -2, -0.5], [2, 2, 0.5]) * spacing
        if np.linalg.norm(p) >= spacing and all(np.linalg.norm(p - q) >= spacing
                                                for q in chosen):
            chosen.append(p)
    return [[float(v) for v in p] for p in chosen]


def control_period_overrides(scenario, period: float) -> dict:
    """``dt`` and ``substeps`` acting every ``period`` s with the scenario's physics step (0:
    the scenario's own, no overrides)."""
    if not period:
        return {}
    ratio = round(period / scenario.dt)
    return {"dt": scenario.dt * ratio, "substeps": scenario.substeps * ratio}


def training_overrides(args, team: int | None = None, shape: str | None = None,
                       part: int = 0) -> dict:
    """Scenario overrides of one training part: duration, team size (with K = the team size,
    the largest in-degree any graph can give), formation shape and spacing, the randomisation,
    the reward version (v2's progress discount set to PPO's gamma) and the control period."""
    overrides: dict = {"duration": args.duration}
    base = get_scenario(args.scenario)
    n = team if team is not None else base.n_followers
    if team is not None:
        overrides.update(n_followers=team, neighbour_slots=team)
    if shape is not None:
        rng = np.random.default_rng([args.seed, part, 0x5A9E])
        low, high = args.spacing_low, args.spacing_high
        spacing = float(rng.uniform(low, high))
        if shape == RANDOM_SHAPE:
            overrides["formation"] = {"offsets": random_offsets(n, spacing, rng),
                                      "spacing": spacing}
        else:
            overrides["formation"] = {"shape": shape, "spacing": spacing}
    if args.randomise:
        # The base graph; the kind is drawn per episode. knn's k: with k = 2 nearest, 4 % of
        # 6-node and 11 % of 7-node position draws give a graph cut off from the leader; with
        # k = 3 (up to 5 nodes) and 4 (more) none of 500 draws did, for teams of 3 to 6 and 8.
        # At most the n other nodes a node has (what the episode's clamp gave before k past
        # them was refused), so a team of 2 draws k = 2 as it always did.
        overrides["topology"] = {"kind": args.graphs.split(",")[0],
                                 "k": min(3 if n <= 4 else 4, n)}
        overrides["randomisation"] = {
            "delay_kinds": ("constant", "uniform", "per_link"), "tau_range": (0.0, args.tau_max),
            "loss_range": (0.0, args.loss_max), "loss_kinds": ("bernoulli", "gilbert_elliott"),
            "topology_kinds": tuple(args.graphs.split(","))}
    overrides.update(control_period_overrides(base, args.control_period))
    rewards = {}
    if args.reward_version >= 2 and args.gamma != LEARNABLE_REWARDS["progress_discount"]:
        rewards = {"progress_discount": args.gamma,
                   "formation_progress": 1.0 / (1.0 - args.gamma)}
    if args.action_rate >= 0:
        rewards["action_rate"] = args.action_rate
    if rewards:
        overrides["rewards"] = rewards
    if args.train_overrides:
        overrides.update(json.loads(args.train_overrides))
    return versioned(args.reward_version, overrides)


def make_envs(args, n_envs: int, seed: int, stagger: bool | None = None):
    """The training VecEnv: one part per team size and formation shape, joined by
    ``MixedVecEnv`` when there are several (part j seeded ``seed + 10_000 j``)."""
    from ..vector import make_vec_env

    stagger = args.stagger if stagger is None else stagger
    teams = list(args.teams) or [None]
    shapes = shape_names(args.shapes) or [None]
    combos = [(t, s) for t in teams for s in shapes]
    if len(combos) == 1:
        team, shape = combos[0]
        return make_vec_env(args.scenario, n_envs=n_envs, seed=seed, stagger=stagger,
                            **training_overrides(args, team, shape))
    from .mixed import MixedVecEnv

    return MixedVecEnv([make_vec_env(args.scenario, n_envs=n_envs, seed=seed + 10_000 * j,
                                     stagger=stagger,
                                     **training_overrides(args, team, shape, part=j))
                        for j, (team, shape) in enumerate(combos)])


def worlds_of(venv) -> list:
    """The BatchedWorlds under a training VecEnv (for the curriculum)."""
    return [part.world for part in getattr(venv, "parts", [venv])]


def set_curriculum(world, tau_max: float, fraction: float) -> None:
    """Draw delays up to ``fraction * tau_max`` from each world's next reset on (every world
    draws from its own ``conditions`` scenario)."""
    tau_range = (0.0, tau_max * fraction)

    def bounded(scenario):
        return dataclasses.replace(scenario, randomisation=dataclasses.replace(
            scenario.randomisation, tau_range=tau_range))

    world.scenario = bounded(world.scenario)
    world.conditions = [bounded(c) for c in world.conditions]


def check_args(args) -> None:
    """``ValueError`` naming the argument for values no run can use."""
    if args.policy not in ("set", "mlp"):
        raise ValueError(f"policy: got {args.policy!r}; allowed: set, mlp")
    multi = len(args.teams) > 1 or len(shape_names(args.shapes)) > 1
    if multi and args.policy != "set":
        raise ValueError(f"teams, shapes: got {args.teams}, {args.shapes!r} with --policy mlp; "
                         "allowed: several parts only with --policy set (a flat MLP reads one "
                         "K)")
    if any(team < 1 for team in args.teams):
        raise ValueError(f"teams: got {args.teams}; allowed: team sizes >= 1")
    allowed = [*SHAPES.names(), "all", RANDOM_SHAPE]
    for shape in (n.strip() for n in args.shapes.split(",") if n.strip()):
        if shape not in allowed:
            raise ValueError(f"shapes: got {shape!r}; allowed: {', '.join(allowed)}")
    low, high = args.spacing_low, args.spacing_high
    if not (0 < low <= high and math.isfinite(high)):
        raise ValueError(f"spacing_low, spacing_high: got {low}, {high}; allowed: 0 < low <= "
                         "high (m)")
    if not (args.tau_max >= 0 and math.isfinite(args.tau_max)):
        raise ValueError(f"tau_max: got {args.tau_max}; allowed: a finite delay >= 0 s")
    if not 0 < args.clip_range:
        raise ValueError(f"clip_range: got {args.clip_range}; allowed: > 0")
    if args.target_kl < 0:
        raise ValueError(f"target_kl: got {args.target_kl}; allowed: >= 0 (0: no early stop)")
    if args.reward_version not in VERSIONS:
        raise ValueError(f"reward_version: got {args.reward_version}; allowed: "
                         f"{', '.join(map(str, VERSIONS))}")
    if not 0 < args.gamma < 1:
        raise ValueError(f"gamma: got {args.gamma}; allowed: 0 < gamma < 1")
    if args.control_period:
        dt = get_scenario(args.scenario).dt
        ratio = args.control_period / dt
        if not (math.isfinite(ratio) and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(f"control_period: got {args.control_period}; allowed: 0 (the "
                             f"scenario's dt) or a whole multiple of its dt, {dt:g} s")
    if args.train_overrides:
        try:
            parsed = json.loads(args.train_overrides)
        except json.JSONDecodeError as exc:
            raise ValueError(f"train_overrides: got {args.train_overrides!r}; allowed: a JSON "
                             f"object of scenario overrides ({exc})") from None
        if not isinstance(parsed, dict):
            raise ValueError(f"train_overrides: got {args.train_overrides!r}; allowed: a JSON "
                             "object of scenario overrides")
    if not 0 <= args.loss_max < 1:
        raise ValueError(f"loss_max: got {args.loss_max}; allowed: 0 <= loss < 1")
    from .extractor import ACTIVATIONS, POOLS

    if args.activation not in ACTIVATIONS:
        raise ValueError(f"activation: got {args.activation!r}; allowed: "
                         f"{', '.join(ACTIVATIONS)}")
    pools = [p for p in args.pooling.split(",") if p]
    if not pools or any(p not in POOLS for p in pools):
        raise ValueError(f"pooling: got {args.pooling!r}; allowed: comma-separated names of "
                         f"{', '.join(POOLS)}")
