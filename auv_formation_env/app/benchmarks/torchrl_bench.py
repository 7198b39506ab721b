"""TorchRL throughput side by side: the native env (:mod:`auv_formation_env.torchrl`) against
the raw SB3 VecEnv over the same batched core, and against TorchRL's ``PettingZooWrapper`` over
the one-world ParallelEnv, for the kinematic ``paper-homogeneous`` and the 6-DoF ``paper-remus``.

Run: ``auv-formation bench --torchrl [--quick] [--json]`` (needs the ``torchrl`` extra). The
three cases of a scenario are timed interleaved in one process (so a loaded machine slows them
alike), each stepping as its users step it: the VecEnv through ``step`` (auto-reset inside),
the TorchRL envs through ``step_and_maybe_reset`` (TorchRL's rollout and collector loop). Every
case runs the numba backend with one torch thread; the figure is the best of the rounds, in
agent-steps/s, with the native env's ratio to each of the other two.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

SCENARIOS = ("paper-homogeneous", "paper-remus")


def _vec_case(scenario: str, worlds: int) -> tuple[Callable[[int], None], int]:
    from ...vector import make_vec_env

    venv = make_vec_env(scenario, n_envs=worlds, seed=0, backend="numba")
    venv.reset()
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (venv.num_envs, 3))

    def run(k: int) -> None:
        for _ in range(k):
            venv.step(actions)

    return run, venv.num_envs


def _torch_loop(env, action_key) -> Callable[[int], None]:
    """``k`` steps of TorchRL's own loop, with one fixed random action."""
    import torch

    root = env.reset()
    generator = torch.Generator().manual_seed(0)
    shape = env.full_action_spec[action_key].shape
    action = (torch.rand(shape, generator=generator) * 0.4 - 0.2).float()
    state = {"root": root}

    def run(k: int) -> None:
        root = state["root"]
        for _ in range(k):
            root[action_key] = action
            _, root = env.step_and_maybe_reset(root)
        state["root"] = root

    return run


def _native_case(scenario: str, worlds: int) -> tuple[Callable[[int], None], int]:
    from ...torchrl import GROUP, make_env

    env = make_env(scenario, worlds, seed=0, backend="numba")
    return _torch_loop(env, (GROUP, "action")), worlds * env.n_agents


def _wrapper_case(scenario: str) -> tuple[Callable[[int], None], int]:
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from ...environment import parallel_env

    env = PettingZooWrapper(env=parallel_env(scenario, backend="numba"), use_mask=False)
    group = next(iter(env.group_map))
    return _torch_loop(env, (group, "action")), len(env.group_map[group])


def run_torchrl(quick: bool = False, rounds: int = 5) -> dict:
    """Time the three cases of each scenario; agent-steps/s and the native env's ratios."""
    import torch

    torch.set_num_threads(1)
    worlds = 64 if quick else 1024
    out = []
    for scenario in SCENARIOS:
        heavy = scenario == "paper-remus"
        table = {"vec_env": (_vec_case(scenario, worlds), 5 if heavy else 20),
                 "torchrl_native": (_native_case(scenario, worlds), 5 if heavy else 20),
                 "pettingzoo_wrapper": (_wrapper_case(scenario), 20 if heavy else 100)}
        best = {}
        for name, ((fn, _), _steps) in table.items():
            fn(1)  # compiles (or loads) the kernels and warms the caches
            best[name] = float("inf")
        for _ in range(1 if quick else rounds):
            for name, ((fn, _), steps) in table.items():
                start = time.perf_counter()
                fn(steps)
                best[name] = min(best[name], time.perf_counter() - start)
        rate = {name: steps * agents / best[name]
                for name, ((_, agents), steps) in table.items()}
        out.append({"scenario": scenario, "worlds": worlds,
                    "agent_steps_per_s": rate,
                    "native_over_vec_env": rate["torchrl_native"] / rate["vec_env"],
                    "native_over_wrapper": rate["torchrl_native"] / rate["pettingzoo_wrapper"]})
    return {"torchrl": out}


def print_torchrl(result: dict) -> None:
    print("TorchRL, interleaved in one process (best of the rounds; agent-steps/s, numba):")
    for row in result["torchrl"]:
        rate = row["agent_steps_per_s"]
        print(f"  {row['scenario']}, {row['worlds']} worlds: VecEnv {rate['vec_env']:,.0f}, "
              f"native TorchRL env {rate['torchrl_native']:,.0f} "
              f"({row['native_over_vec_env']:.0%} of the VecEnv), "
              f"PettingZooWrapper over the ParallelEnv {rate['pettingzoo_wrapper']:,.0f} "
              f"(native {row['native_over_wrapper']:.1f}x)")
