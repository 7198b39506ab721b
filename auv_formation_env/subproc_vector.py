"""The batched VecEnv spread over processes, for scenarios heavy enough that one core is the limit
(6-DoF fleets, large hybrid graphs).

``make_subproc_vec_env(scenario, n_procs, worlds_per_proc, seed=s)`` starts ``n_procs`` worker
processes, each running one :class:`~.vector.AUVFormationVecEnv` of ``worlds_per_proc`` worlds; the
worlds are numbered across processes, and world w still plays the episodes of a ParallelEnv seeded
``s + w``. So the result is the same VecEnv, sub-environment for sub-environment and bit for bit,
as ``make_vec_env(scenario, n_procs * worlds_per_proc, seed=s)`` in one process (tested); only
the time differs. The pattern is SB3's ``SubprocVecEnv``, with a batched core in each process
instead of one environment.
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .task.scenario import Scenario, get_scenario
from .validation import InputError
from .vector import AUVFormationVecEnv, render_fps


def _worker(remote, scenario: Scenario, worlds: int, first_world: int,
            seed: int | None, render_mode: str | None) -> None:
    """One process: a VecEnv of its worlds, answering the parent's commands until "close"."""
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    venv = AUVFormationVecEnv(scenario, n_envs=worlds, seed=None, render_mode=render_mode)
    venv.seed(None if seed is None else seed + first_world)
    try:
        while True:
            command, data = remote.recv()
            if command == "step":
                venv.step_async(data)
                remote.send(venv.step_wait())
            elif command == "reset":
                remote.send((venv.reset(), venv.reset_infos))
            elif command == "seed":
                remote.send(venv.seed(None if data is None else data + first_world))
            elif command == "call":
                name, args, kwargs = data
                remote.send(getattr(venv, name)(*args, **kwargs))
            elif command == "attr":
                remote.send(getattr(venv, data))
            elif command == "close":
                remote.send(None)
                break
            else:
                raise InputError(f"command: got {command!r}")
    finally:
        remote.close()


class SubprocBatchedVecEnv(VecEnv):
    """See the module docstring. Sub-environment ``w * N + i`` is agent i of world w, as in
    :class:`~.vector.AUVFormationVecEnv`. ``get_attr`` and ``env_method`` go to the processes
    that hold the sub-environments named, once each, and each index gets its own process's
    answer."""

    def __init__(self, scenario: str | Scenario, n_procs: int = 2, worlds_per_proc: int = 64,
                 seed: int | None = None, start_method: str = "spawn",
                 render_mode: str | None = None, **overrides: Any):
        for name, value in (("n_procs", n_procs), ("worlds_per_proc", worlds_per_proc)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name}: got {value!r}; allowed: an integer >= 1")
        self.render_mode = render_mode  # before the base __init__, which reads it
        self.scenario = get_scenario(scenario, **overrides)
        probe = AUVFormationVecEnv(self.scenario, n_envs=1)
        self.n_agents, self.n_worlds = probe.n_agents, n_procs * worlds_per_proc
        self.per_proc = worlds_per_proc * self.n_agents
        context = mp.get_context(start_method)
        self._remotes, self._processes = [], []
        for p in range(n_procs):
            remote, child = context.Pipe()
            process = context.Process(target=_worker, daemon=True,
                                      args=(child, self.scenario, worlds_per_proc,
                                            p * worlds_per_proc, seed, render_mode))
            process.start()
            child.close()
            self._remotes.append(remote)
            self._processes.append(process)
        self.closed = False
        super().__init__(n_procs * self.per_proc, probe.observation_space, probe.action_space)
        self.metadata = {**self.metadata, "render_fps": render_fps(self.scenario)}

    def reset(self) -> np.ndarray:
        for remote in self._remotes:
            remote.send(("reset", None))
        results = [remote.recv() for remote in self._remotes]
        self.reset_infos = [info for _, infos in results for info in infos]
        return np.concatenate([obs for obs, _ in results])

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions).reshape(self.num_envs, -1)
        for p, remote in enumerate(self._remotes):
            remote.send(("step", actions[p * self.per_proc:(p + 1) * self.per_proc]))

    def step_wait(self):
        results = [remote.recv() for remote in self._remotes]
        obs, rewards, dones, infos = zip(*results, strict=True)
        return (np.concatenate(obs), np.concatenate(rewards), np.concatenate(dones),
                [info for part in infos for info in part])

    def seed(self, seed: int | None = None):
        for remote in self._remotes:
            remote.send(("seed", seed))
        return [s for remote in self._remotes for s in remote.recv()]

    def episode_conditions(self) -> list[dict]:
        """One dict per world, across the processes."""
        for remote in self._remotes:
            remote.send(("call", ("episode_conditions", (), {})))
        return [c for remote in self._remotes for c in remote.recv()]

    def close(self) -> None:
        if self.closed:
            return
        for remote in self._remotes:
            remote.send(("close", None))
            remote.recv()
        for process in self._processes:
            process.join()
        self.closed = True

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def _ask(self, message: tuple, indices) -> list[Any]:
        """Send ``message`` once to each process holding a sub-environment named, and answer
        each index with its own process's reply (a process's VecEnv answers for its worlds)."""
        wanted = self._indices(indices)
        for k in wanted:
            if not (isinstance(k, (int, np.integer)) and 0 <= k < self.num_envs):
                raise InputError(f"indices: got {k!r}; allowed: integers in [0, {self.num_envs})")
        procs = sorted({int(k) // self.per_proc for k in wanted})
        for p in procs:
            self._remotes[p].send(message)
        replies = {p: self._remotes[p].recv() for p in procs}
        return [replies[int(k) // self.per_proc] for k in wanted]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return self._ask(("attr", attr_name), indices)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise InputError(f"set_attr: {attr_name!r} cannot be set across processes; allowed: "
                         "build the environment with the value instead")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """Runs once in each process that holds a sub-environment named."""
        return self._ask(("call", (method_name, method_args, method_kwargs)), indices)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self):
        for remote in self._remotes:
            remote.send(("call", ("get_images", (), {})))
        return [image for remote in self._remotes for image in remote.recv()]


def make_subproc_vec_env(scenario: str | Scenario = "paper-homogeneous", n_procs: int = 2,
                         worlds_per_proc: int = 64, seed: int | None = None,
                         **overrides: Any) -> SubprocBatchedVecEnv:
    """``n_procs`` processes of ``worlds_per_proc`` worlds each, as one SB3 VecEnv."""
    return SubprocBatchedVecEnv(scenario, n_procs, worlds_per_proc, seed, **overrides)
