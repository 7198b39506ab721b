"""DAgger warm start for ``train/ppo.py``'s ``--imitate``: the network regressed on an expert
policy's actions along trajectories that the network increasingly drives itself. A policy whose
history has this is an imitation warm start; its ``meta.json`` says so."""

from __future__ import annotations

import numpy as np


def imitate(model, venv, args, expert) -> list[dict]:
    """DAgger warm start: each round steps ``venv`` ``imitate_steps`` times, a falling share of
    the sub-environments driven by ``expert`` (a policy with ``predict``, built for the padded
    observation) and the rest by the network, labels every observation with
    the expert's action, and regresses the network's mean action on all labels so far."""
    import torch

    from .curve import act

    policy = model.policy
    optimizer = torch.optim.Adam(policy.parameters(), lr=args.imitate_lr)
    rng = np.random.default_rng(args.seed)
    inputs, labels, log = [], [], []
    obs = venv.reset()
    for round_ in range(args.imitate_rounds):
        share = 1.0 - round_ / max(args.imitate_rounds - 1, 1)
        for _ in range(args.imitate_steps):
            target = np.asarray(expert.predict(obs)[0], dtype=np.float32)
            inputs.append(obs)
            labels.append(target)
            driven = rng.random(len(obs)) < share
            action = np.where(driven[:, None], target, act(model, obs))
            obs, *_ = venv.step(action)
        x = torch.as_tensor(np.concatenate(inputs))
        y = torch.as_tensor(np.concatenate(labels))
        policy.set_training_mode(True)
        losses = []
        for _ in range(args.imitate_epochs):
            order = torch.as_tensor(rng.permutation(len(x)))
            for start in range(0, len(x), args.batch_size):
                idx = order[start:start + args.batch_size]
                mean = policy.get_distribution(x[idx]).distribution.mean
                loss = torch.mean((mean - y[idx]) ** 2)
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                losses.append(loss.item())
        policy.set_training_mode(False)
        log.append({"imitation_round": round_, "expert_share": share, "samples": len(x),
                    "mse_last_epoch": float(np.mean(losses[-max(1, len(x) // args.batch_size):]))})
    return log
