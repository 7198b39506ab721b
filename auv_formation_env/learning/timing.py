"""SB3's PPO and a VecEnv wrapper that time where a training run's wall time goes: the
environment's steps, the rest of rollout collection (policy forward passes, the buffer) and the
optimisation (``summary.json``'s ``time_s``)."""

from __future__ import annotations

import time


def timed_classes():
    """SB3's PPO and a VecEnv wrapper that time rollout collection, the environment's steps and
    the optimisation (defined on call, so that --help and bad arguments import no SB3)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        """Accumulates the wall time spent stepping and resetting the environment."""

        def __init__(self, venv):
            super().__init__(venv)
            self.env_time = 0.0
            self.last_formation_error = None

        def reset(self):
            began = time.perf_counter()
            out = self.venv.reset()
            self.env_time += time.perf_counter() - began
            return out

        def step_wait(self):
            began = time.perf_counter()
            out = self.venv.step_wait()
            self.env_time += time.perf_counter() - began
            self.last_formation_error = self.venv.last_formation_error
            return out

    class TimedPPO(PPO):
        """SB3's PPO, timing its rollout collection and its optimisation."""

        rollout_time = 0.0
        train_time = 0.0
        env_timer = None

        rollout_env_time = 0.0

        def collect_rollouts(self, *a, **k):
            began = time.perf_counter()
            env_before = self.env_timer.env_time if self.env_timer is not None else 0.0
            try:
                return super().collect_rollouts(*a, **k)
            finally:
                self.rollout_time += time.perf_counter() - began
                if self.env_timer is not None:
                    self.rollout_env_time += self.env_timer.env_time - env_before

        def train(self) -> None:
            began = time.perf_counter()
            super().train()
            self.train_time += time.perf_counter() - began

        def _excluded_save_params(self) -> list[str]:
            return [*super()._excluded_save_params(), "env_timer"]

        def timing(self, eval_time: float) -> dict:
            """Wall time (s) by part: the environment's step, the rest of the rollout (policy
            forward passes, the rollout buffer, callbacks less evaluation) and the optimisation."""
            env = self.rollout_env_time  # the steps inside rollouts (not the first reset)
            return {"environment": env,
                    "rollout_policy_and_buffer": self.rollout_time - env - eval_time,
                    "optimisation": self.train_time, "evaluation": eval_time}

    return TimedPPO, TimedVecEnv
