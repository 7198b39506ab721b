"""Each reward term's scale along rollouts of several policies, on the training conditions.

Answers: does the reward's optimum coincide with a low formation error, and what does the
exploration noise of PPO's Gaussian cost? For each policy (optionally with Gaussian noise of
standard deviation sigma added to its normalised action, clipped to [-1, 1], as PPO explores),
it runs ``--n-envs`` worlds of 20 s and prints the mean per agent-step of every weighted term,
their sum (the reward), the undiscounted return per agent and episode, and the RMS formation
error over the last quarter.

    python train/reward_scales.py --teams 4 --policies predictor paper-consensus zero random
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def rollout(policy: str, sigma: float, team: int, n_envs: int, seed: int, overrides: dict,
            scenario: str = "paper-homogeneous", randomise: bool = True) -> dict:
    import ppo  # train/ppo.py: the script's folder is on sys.path

    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.vector import make_vec_env

    args = ppo.Args(scenario=scenario, randomise=randomise)
    kw = ppo.training_overrides(args, team)
    kw.update(overrides)
    env = make_vec_env(scenario, n_envs=n_envs, seed=seed, **kw)
    scen = env.scenario
    expert = None if policy == "zero" else resolve_policy(
        policy, env.world.layout.slots, scen.max_acceleration, scen)
    sums: dict[str, float] = {}
    recorded = []
    step = env.world.step

    def traced(actions):
        result = step(actions)
        recorded.append(result.terms)
        return result

    env.world.step = traced
    rng = np.random.default_rng(seed)
    obs = env.reset()
    trace = []
    n = env.n_worlds
    while True:
        action = np.zeros((env.num_envs, 3), np.float32) if expert is None else \
            np.asarray(expert.predict(obs)[0], dtype=np.float32)
        if sigma > 0:
            action = np.clip(action + sigma * rng.standard_normal(action.shape), -1, 1)
        obs, _, done, _ = env.step(action)
        trace.append(env.last_formation_error.reshape(n, -1).mean(axis=1))
        if done.all():
            break
    steps = len(recorded)
    for terms in recorded:
        for name, value in terms.items():
            sums[name] = sums.get(name, 0.0) + float(np.mean(value))
    per_step = {name: value / steps for name, value in sums.items()}
    per_step["reward"] = sum(per_step.values())
    trace = np.array(trace)
    quarter = trace[int(0.75 * steps):]
    return {"policy": policy, "sigma": sigma, "team": team,
            "per_step": {k: round(v, 4) for k, v in per_step.items()},
            "return_per_agent": round(per_step["reward"] * steps, 1),
            "formation_error_last_quarter_m": round(float(np.sqrt(np.mean(quarter**2))), 3),
            "formation_error_mean_m": round(float(trace.mean()), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=["predictor", "paper-consensus",
                                                            "zero", "random"])
    parser.add_argument("--sigmas", nargs="+", type=float, default=[0.0])
    parser.add_argument("--teams", nargs="+", type=int, default=[4])
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--seed", type=int, default=70_000)
    parser.add_argument("--rewards", type=json.loads, default={},
                        help='reward weight overrides, e.g. \'{"control_effort": 0}\'')
    args = parser.parse_args()
    overrides = {"rewards": args.rewards} if args.rewards else {}
    for team in args.teams:
        for policy in args.policies:
            for sigma in args.sigmas:
                print(json.dumps(rollout(policy, sigma, team, args.n_envs, args.seed,
                                         overrides)), flush=True)


if __name__ == "__main__":
    main()
