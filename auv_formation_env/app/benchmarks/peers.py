"""Side by side: MPE2's ``simple_spread`` (the usual PettingZoo reference, N = 10), VMAS's
``simple_spread`` (N = 10, 1,024 worlds on the CPU, one torch thread; the vectorised reference)
and our cases, timed interleaved in one process so that a loaded or throttled machine slows
every case alike, and reported as agent-steps/s with the ratios to MPE2 and to VMAS.

Run: ``auv-formation bench --peers [--quick] [--json]``. MPE2 is the ``bench`` extra
(``pip install auv-formation-env[bench]``); without it our cases are still timed and MPE2 is
reported as missing. VMAS is optional and not an extra (it needs the old ``gym``:
``pip install vmas gym``); without it its row says so. Each case takes ``rounds`` timed blocks,
one per round, in rotation; the figure is its best block (the least disturbed). One thread:
set ``OMP_NUM_THREADS=1``. Actions are random, drawn once per case. The numba kernels are
compiled (or loaded from the cache) before the timing starts, and that first-call time is
reported separately. The hybrid-graph row is the kinematic ParallelEnv at 1,000 followers in
clusters of 50 (:func:`.env.hybrid_scenario`; 200 with ``--quick``).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ...extras import install_command
from .env import _scenario


def simple_spread():
    """MPE2's ``simple_spread`` module, whichever version it ships (``_v3`` in mpe2 1.1,
    ``_v4`` in 1.2), or None without mpe2."""
    import importlib

    for version in (4, 3):
        try:
            return importlib.import_module(f"mpe2.simple_spread_v{version}")
        except ImportError:
            continue
    return None


def _mpe2_case(n: int) -> Callable[[int], None] | None:
    module = simple_spread()
    if module is None:
        return None
    env = module.parallel_env(N=n, max_cycles=10**9, continuous_actions=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = {a: rng.uniform(0, 1, env.action_space(a).shape).astype(np.float32)
               for a in env.agents}

    def run(k: int) -> None:
        for _ in range(k):
            env.step(actions)

    return run


def _vmas_case(n: int, worlds: int) -> Callable[[int], None] | None:
    try:
        import torch
        import vmas
    except Exception:  # not installed, or its old gym broken: the row says it is missing
        return None
    torch.set_num_threads(1)  # one thread, as every case here (the process keeps it)
    env = vmas.make_env("simple_spread", num_envs=worlds, device="cpu", continuous_actions=True,
                        n_agents=n, seed=0)
    env.reset()
    generator = torch.Generator().manual_seed(0)
    actions = [torch.rand(worlds, 2, generator=generator) * 2 - 1 for _ in range(n)]

    def run(k: int) -> None:
        for _ in range(k):
            env.step(actions)

    return run


def _parallel_case(model: str, n: int, backend: str) -> Callable[[int], None]:
    from ...environment import AUVFormationEnv

    env = AUVFormationEnv("paper-homogeneous", backend=backend, **_scenario(model, n))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = {a: v for a, v in zip(env.agents, rng.uniform(-0.2, 0.2, (n, 3)), strict=True)}

    def run(k: int) -> None:
        for _ in range(k):
            env.step(actions)

    return run


def _hybrid_case(n: int) -> Callable[[int], None]:
    from ...environment import AUVFormationEnv
    from .env import hybrid_scenario

    env = AUVFormationEnv("paper-homogeneous", backend="numba", **hybrid_scenario(n))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = {a: v for a, v in zip(env.agents, rng.uniform(-0.2, 0.2, (len(env.agents), 3)),
                                    strict=True)}

    def run(k: int) -> None:
        for _ in range(k):
            env.step(actions)

    return run


def _vec_case(model: str, slots: int, n: int, backend: str) -> Callable[[int], None]:
    from ...vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=slots // n, seed=0, backend=backend,
                        **_scenario(model, n))
    venv.reset()
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (venv.num_envs, 3))

    def run(k: int) -> None:
        for _ in range(k):
            venv.step(actions)

    return run


def cases(quick: bool = False) -> list[dict]:
    """The cases: name, agents per env-step, steps per timed block, and the step function."""
    slots = 256 if quick else 4096
    hybrid = 200 if quick else 1000  # kinematic followers, clusters of 50 (benchmarks.env)
    rows = [
        ("mpe2 simple_spread N=10", 10, 60, lambda: _mpe2_case(10)),
        (f"vmas simple_spread N=10, {64 if quick else 1024} worlds", 10 * (64 if quick else 1024),
         5 if quick else 20,
         lambda: _vmas_case(10, 64 if quick else 1024)),
        ("ParallelEnv 6-DoF REMUS 100 N=10 (numba)", 10, 300,
         lambda: _parallel_case("fossen6dof", 10, "numba")),
        ("ParallelEnv 6-DoF REMUS 100 N=10 (numpy)", 10, 30,
         lambda: _parallel_case("fossen6dof", 10, "numpy")),
        ("ParallelEnv kinematic N=4 (numba)", 4, 300,
         lambda: _parallel_case("kinematic", 4, "numba")),
        (f"ParallelEnv hybrid graph N={hybrid} (numba)", hybrid, 10,
         lambda: _hybrid_case(hybrid)),
        (f"VecEnv 6-DoF {slots} slots (numba)", slots, 5 if quick else 20,
         lambda: _vec_case("fossen6dof", slots, 4, "numba")),
        (f"VecEnv 6-DoF {slots} slots (numpy)", slots, 5 if quick else 10,
         lambda: _vec_case("fossen6dof", slots, 4, "numpy")),
        (f"VecEnv kinematic {slots} slots (numba)", slots, 5 if quick else 20,
         lambda: _vec_case("kinematic", slots, 4, "numba")),
    ]
    out = []
    for name, agents, steps, make in rows:
        start = time.perf_counter()
        fn = make()
        if fn is not None:
            fn(1)  # the first step compiles (or loads) every kernel the case uses
        out.append({"case": name, "agents": agents, "steps": max(steps // 10, 3) if quick
                    else steps, "fn": fn, "setup_s": time.perf_counter() - start})
    return out


def run_peers(quick: bool = False, rounds: int = 5) -> dict:
    """Time every case ``rounds`` times, interleaved; agent-steps/s and the ratio to MPE2."""
    table = cases(quick)
    for row in table:
        if row["fn"] is not None:
            row["fn"](max(row["steps"] // 5, 1))  # warm-up
        row["best"] = float("inf")
    for _ in range(2 if quick else rounds):
        for row in table:
            if row["fn"] is None:
                continue
            start = time.perf_counter()
            row["fn"](row["steps"])
            row["best"] = min(row["best"], time.perf_counter() - start)
    def rate(row):
        return row["steps"] * row["agents"] / row["best"] if row["fn"] is not None else None

    mpe, vmas = rate(table[0]), rate(table[1])
    missing = [f"mpe2 not installed ({install_command('bench')})",
               "vmas not installed (pip install vmas gym)"]
    result = []
    for k, row in enumerate(table):
        entry = {"case": row["case"], "setup_and_first_step_s": row["setup_s"]}
        if row["fn"] is None:
            entry["missing"] = missing[k] if k < 2 else "unavailable"
        else:
            entry["env_steps_per_s"] = row["steps"] / row["best"]
            entry["agent_steps_per_s"] = rate(row)
            if mpe:
                entry["ratio_to_mpe2"] = entry["agent_steps_per_s"] / mpe
            if vmas:
                entry["ratio_to_vmas"] = entry["agent_steps_per_s"] / vmas
        result.append(entry)
    return {"peers": result}


def print_peers(result: dict) -> None:
    print("Side by side, interleaved in one process (best of the rounds; agent-steps/s):")
    for row in result["peers"]:
        if "missing" in row:
            print(f"  {row['case']:<46} {row['missing']}")
            continue
        ratio = f"{row['ratio_to_mpe2']:7.2f}x mpe2" if "ratio_to_mpe2" in row else ""
        if "ratio_to_vmas" in row:
            ratio += f" {row['ratio_to_vmas']:6.2f}x vmas"
        print(f"  {row['case']:<46} {row['env_steps_per_s']:>10,.0f} env-steps/s "
              f"{row['agent_steps_per_s']:>12,.0f} agent-steps/s {ratio}"
              f"  (set-up + first step {row['setup_and_first_step_s']:.2f} s)")
