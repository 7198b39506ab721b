"""Train a shared formation policy with SB3 PPO on the project's batched VecEnv.

One file, in the manner of CleanRL: the arguments are a dataclass (one docstring line per field),
parsed with argparse. Every follower of every world is one sub-environment of one policy
(parameter sharing). The run folder ``<out>/<scenario>__ppo__seed<seed>/`` holds:
- ``args.json``;
- ``model.zip`` and ``model.pkl`` (the VecNormalize observation statistics), written at the end;
- ``checkpoints/`` (model plus normalisation, every ``checkpoint_every`` steps), which ``--resume``
  continues from;
- ``tb/`` (TensorBoard logs);
- ``eval.csv``: deterministic evaluation on fixed validation seeds every ``eval_every`` steps,
  with the held-out curve (by default paper-homogeneous on the paper, ring, star and random
  graphs at 0 and 0.5 s, seeds 50_000, ...) and ``eval_curve.png`` of it beside the model;
- ``best.zip`` (and ``best.json``): the checkpoint best on the validation curve's mean, the one
  to ship (choose on validation seeds, report on others);
- ``summary.json``: the final evaluation, throughput and where the wall time went.

The reward is the environment's v2 by default (``--reward-version``): the potential-based
formation-progress term (with c = 1 / (1 - gamma) at PPO's gamma) and the action-rate penalty of
:mod:`auv_formation_env.task.versions`. The environments, the validation curve, the imitation
warm start and the timing live in :mod:`auv_formation_env.learning` (``recipe``, ``curve``,
``imitation``, ``timing``).

``--policy set`` (the default) is the permutation-invariant ``SlotSetExtractor`` with a fixed,
K-invariant scaling (rewards alone are normalised); ``--policy mlp`` the flat MLP of ``ppo-paper``
with VecNormalize observation statistics. ``--randomise`` draws a graph, a delay model and bound
and a loss model and rate per episode and world; ``--teams 3 4 5 6`` trains every team size at once
(one VecEnv each, observations padded to the largest K with empty slots).

Example (a smoke run; the shipped policies' commands are in the README):

    python train/ppo.py --total-timesteps 20000 --n-envs 8 --seed 0
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from auv_formation_env.learning.recipe import (
    check_args,
    make_envs,
    set_curriculum,
    training_overrides,
    worlds_of,
)
from auv_formation_env.util.dataclass_cli import parse_dataclass


@dataclass
class Args:
    """Training arguments; each becomes a ``--kebab-case`` command-line option."""

    scenario: str = "paper-random-delay"
    """scenario preset; the default draws delays per episode up to 1.5 s, past the paper's 0.5 s"""
    duration: float = 20.0
    """episode length (s) during training (the preset's own is 60 s)"""
    n_envs: int = 16
    """worlds stepped together; sub-environments = n_envs x followers"""
    total_timesteps: int = 1_000_000
    """agent-steps to train for (summed over sub-environments)"""
    seed: int = 0
    """seed of the environments, the policy initialisation and PPO's sampling"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    n_steps: int = 128
    """rollout length per sub-environment"""
    batch_size: int = 1024
    """minibatch size"""
    n_epochs: int = 5
    """optimisation epochs per rollout"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    ent_coef: float = 0.0
    """entropy bonus"""
    clip_range: float = 0.2
    """PPO's clip range of the probability ratio"""
    target_kl: float = 0.0
    """stop an update's epochs early once the approximate KL passes 1.5 x this (0: never)"""
    share_extractor: bool = True
    """one features extractor for the policy and the value function; --no-share-extractor gives
    the value function its own (copied from the policy's with --init-from), so the value loss
    cannot move the policy's features"""
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """hidden layer sizes of the policy and value networks"""
    policy: str = "set"
    """set (permutation-invariant SlotSetExtractor, any K) or mlp (flat, one K)"""
    log_std_init: float = 0.0
    """initial log standard deviation of the Gaussian actions (0: sigma = 1, the full range)"""
    hidden: int = 64
    """width of the set extractor's slot encoder and own encoding"""
    normalize: bool = True
    """normalise rewards, and for --policy mlp observations (statistics saved beside the model)"""
    randomise: bool = False
    """per episode and world: a graph of --graphs, delay model constant, uniform or per_link with
    bound U(0, --tau-max), Bernoulli or bursty (Gilbert-Elliott) loss with mean U(0, --loss-max)"""
    graphs: str = "ring,line,star,complete,random,knn"
    """graph kinds drawn with --randomise (comma-separated)"""
    tau_max: float = 1.5
    """largest delay bound drawn with --randomise (s)"""
    loss_max: float = 0.2
    """largest mean loss drawn with --randomise"""
    train_overrides: str = ""
    """JSON of scenario overrides for the training VecEnvs only (not the evaluation's held-out
    curve), e.g. '{"rewards": {"success": 1.0}, "success_threshold": 0.25}'"""
    teams: list[int] = field(default_factory=list)
    """team sizes trained together, one VecEnv of n_envs worlds each (default: the scenario's)"""
    shapes: str = ""
    """formation shapes trained together (comma-separated registered shapes, 'all', 'random'
    for offsets drawn per part), one VecEnv per team size and shape (default: the scenario's)"""
    spacing_low: float = 5.0
    """with --shapes: each part's spacing is drawn uniformly from [--spacing-low,
    --spacing-high] (m)"""
    spacing_high: float = 5.0
    """upper end of the spacing draw (m)"""
    reward_version: int = 2
    """environment version of the reward: 2, the learnable one (potential-based progress term
    and action-rate penalty, auv_formation_env.task.versions), or 1 (per-step levels only)"""
    action_rate: float = -1.0
    """weight of the action-rate penalty (negative: the version's own, 0.05 in v2)"""
    stagger: bool = True
    """spread the worlds' episode phases: each world's first episode ends at a random step"""
    control_period: float = 0.0
    """seconds between actions (a whole multiple of the scenario's dt, the physics sub-stepped
    to keep its step): 0 keeps the scenario's dt"""
    pooling: str = "mean,max"
    """pools of the set extractor over the slots: mean, max and optionally sum (degree-aware)"""
    activation: str = "tanh"
    """activation of the set extractor and the heads: tanh, softsign or relu (relu and
    softsign are several times cheaper than tanh on the CPU)"""
    init_from: str = ""
    """start from the weights of this model.zip (e.g. a run's checkpoints/imitation.zip), with
    the log-std of --log-std-init"""
    value_warmup: int = 0
    """agent-steps at the start during which only the value head learns (the policy, its
    log-std and the shared extractor frozen), so PPO's first advantages come from a fitted critic"""
    imitate: str = ""
    """warm start: DAgger on this policy name (e.g. predictor) before PPO; empty: none"""
    imitate_rounds: int = 4
    """DAgger rounds; the expert drives a share 1, ..., 0 of the sub-environments, linearly"""
    imitate_steps: int = 200
    """environment steps per DAgger round (each gives one labelled sample per sub-environment)"""
    imitate_epochs: int = 3
    """passes over the aggregated samples after each round"""
    imitate_lr: float = 1e-3
    """Adam learning rate of the imitation (mean action regressed on the expert's, MSE)"""
    curriculum: bool = False
    """delay curriculum: the upper bound of the drawn delay grows linearly over the first half"""
    eval_every: int = 50_000
    """evaluate every this many agent-steps"""
    eval_seeds: int = 5
    """evaluation episodes, on seeds 10_000, 10_001, ... (training scenario) and 50_000, ...
    (the held-out curve)"""
    heldout_curve: bool = True
    """also evaluate on --heldout-scenario over --heldout-graphs x --heldout-delays (validation
    seeds 50_000, ...); the checkpoint best on their mean is kept as best.zip"""
    heldout_scenario: str = "paper-homogeneous"
    """preset of the validation curve"""
    heldout_graphs: str = "paper,ring,star,random"
    """graphs of the validation curve (comma-separated)"""
    heldout_delays: str = "0,0.5"
    """constant delays of the validation curve (s, comma-separated)"""
    heldout_duration: float = 20.0
    """episode length of the validation curve (s)"""
    checkpoint_every: int = 100_000
    """checkpoint every this many agent-steps"""
    out: str = "runs"
    """folder holding the run folders"""
    resume: bool = False
    """continue from the newest checkpoint of this run"""
    torch_threads: int = 1
    """torch CPU threads; one is fastest for these small networks on small machines"""
    progress: bool = True
    """show a progress bar"""


def parse_args(argv: list[str] | None = None) -> Args:
    return parse_dataclass(Args, argv, __doc__.splitlines()[0])


def run_name(args: Args) -> str:
    return f"{args.scenario}__ppo__seed{args.seed}"


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    check_args(args)
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_formation_env.learning.checkpoints import (
        freeze_policy,
        newest_checkpoint,
        run_provenance,
        save_model,
    )
    from auv_formation_env.learning.curve import append_eval, evaluate, plot_curve
    from auv_formation_env.learning.extractor import slots_of
    from auv_formation_env.learning.imitation import imitate
    from auv_formation_env.learning.timing import timed_classes
    from auv_formation_env.util.atomic import atomic_write_text
    from auv_formation_env.util.runtime import keep_freed_memory

    keep_freed_memory()
    torch.set_num_threads(args.torch_threads)
    folder = Path(args.out) / run_name(args)
    checkpoints = folder / "checkpoints"
    checkpoints.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "args.json", json.dumps(dataclasses.asdict(args), indent=2))
    if not (folder / "run.json").exists():  # where the run came from (train/ship.py reads it)
        provenance = run_provenance(Path(__file__), argv)
        atomic_write_text(folder / "run.json", json.dumps(provenance, indent=2))

    TimedPPO, TimedVecEnv = timed_classes()
    print(json.dumps({"training_scenario_overrides": training_overrides(args)}))
    base = make_envs(args, args.n_envs, args.seed)
    timed = TimedVecEnv(base)
    venv = VecMonitor(timed)
    newest = newest_checkpoint(checkpoints) if args.resume else None
    if newest is not None:
        stats = newest.with_suffix(".pkl")
        venv = VecNormalize.load(str(stats), venv) if stats.exists() else venv
        model = TimedPPO.load(str(newest), env=venv, device="cpu")
        print(f"resuming from {newest} at {model.num_timesteps} steps")
    else:
        if args.resume:
            print("no checkpoint to resume from; starting afresh")
        if args.normalize:
            venv = VecNormalize(venv, gamma=args.gamma, norm_obs=args.policy == "mlp")
        tensorboard = str(folder / "tb") if _has_tensorboard() else None
        if args.policy == "set":
            from auv_formation_env.learning.extractor import policy_kwargs

            kwargs = policy_kwargs(args.hidden, args.net_arch,
                                   tuple(p for p in args.pooling.split(",") if p),
                                   args.activation)
        else:
            kwargs = {"net_arch": list(args.net_arch)}
        kwargs["log_std_init"] = args.log_std_init
        kwargs["share_features_extractor"] = args.share_extractor
        model = TimedPPO(
            "MlpPolicy", venv, learning_rate=args.learning_rate, n_steps=args.n_steps,
            batch_size=args.batch_size, n_epochs=args.n_epochs, gamma=args.gamma,
            gae_lambda=args.gae_lambda, ent_coef=args.ent_coef, seed=args.seed,
            clip_range=args.clip_range, target_kl=args.target_kl or None,
            policy_kwargs=kwargs, tensorboard_log=tensorboard, device="cpu", verbose=0,
        )
    model.env_timer = timed
    if newest is None and args.init_from:
        from stable_baselines3.common.save_util import load_from_zip_file

        # The network only: a fresh Adam (the source's state is of another loss, and of other
        # parameter groups when the extractor is not shared). A shared-extractor source holds
        # the extractor under all three names, so an unshared value extractor starts as a copy.
        _, params, _ = load_from_zip_file(args.init_from, device="cpu")
        model.policy.load_state_dict(params["policy"], strict=True)
        with torch.no_grad():  # the exploration noise of this run, not of the source's
            model.policy.log_std.fill_(args.log_std_init)
        print(f"weights from {args.init_from}")
        # The starting network's score, the "before" of the curve.
        append_eval(folder / "eval.csv", {"steps": 0, **evaluate(model, args),
                                           "agent_steps_per_s": 0.0})

    class Periodic(BaseCallback):
        """Checkpoints, evaluation on fixed seeds, and the optional delay curriculum."""

        def __init__(self):
            super().__init__()
            self.next_eval = (model.num_timesteps // args.eval_every + 1) * args.eval_every
            self.next_save = (model.num_timesteps // args.checkpoint_every + 1) * \
                args.checkpoint_every
            self.start = time.perf_counter()
            self.start_steps = model.num_timesteps
            self.eval_time = 0.0
            self.best = math.inf
            if (folder / "best.json").exists():  # a resumed run keeps its best so far
                saved = json.loads((folder / "best.json").read_text())["validation"]
                self.best = saved.get("heldout_mean", saved["formation_error_rms"])

        def _on_rollout_start(self) -> None:
            freeze_policy(model, self.num_timesteps < args.value_warmup)
            if args.curriculum:
                fraction = min(1.0, 2 * self.num_timesteps / args.total_timesteps)
                for world in worlds_of(base):
                    set_curriculum(world, tau_max, fraction)

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_save:
                save_model(model, checkpoints / f"step_{self.num_timesteps:012d}")
                self.next_save += args.checkpoint_every
            if self.num_timesteps >= self.next_eval:
                began = time.perf_counter()
                row = evaluate(model, args)
                self.eval_time += time.perf_counter() - began
                rate = (self.num_timesteps - self.start_steps) / (
                    time.perf_counter() - self.start - self.eval_time)
                row = {"steps": self.num_timesteps, **row, "agent_steps_per_s": rate}
                append_eval(folder / "eval.csv", row)
                score = row.get("heldout_mean", row["formation_error_rms"])
                if score < self.best:
                    self.best = score
                    save_model(model, folder / "best")
                    atomic_write_text(folder / "best.json", json.dumps(
                        {"steps": self.num_timesteps, "validation": row}, indent=2))
                for key, value in row.items():
                    self.logger.record(f"eval/{key}", value)
                self.next_eval += args.eval_every
            return True

    if newest is None and args.imitate:
        began = time.perf_counter()
        from auv_formation_env.app.policies import resolve_policy

        scenario = worlds_of(base)[0].scenario
        slots = slots_of(venv.observation_space.shape[-1]).slots
        expert = resolve_policy(args.imitate, slots, scenario.max_acceleration, scenario)
        for row in imitate(model, base, args, expert):
            print(json.dumps(row))
        imitation_time = time.perf_counter() - began
        row = {"steps": 0, **evaluate(model, args), "agent_steps_per_s": 0.0}
        append_eval(folder / "eval.csv", row)
        save_model(model, checkpoints / "imitation")
        atomic_write_text(folder / "imitation.json", json.dumps(
            {"wall_time_s": imitation_time, "eval": row}, indent=2))

    tau_max = args.tau_max if args.randomise else \
        worlds_of(base)[0].scenario.randomisation.tau_range[1]
    remaining = max(args.total_timesteps - model.num_timesteps, 0)
    periodic = Periodic()
    started = time.perf_counter()
    model.learn(remaining, callback=CallbackList([periodic]), tb_log_name="ppo",
                reset_num_timesteps=newest is None,
                progress_bar=args.progress and _has_progress_bar())
    elapsed = time.perf_counter() - started
    save_model(model, folder / "model")
    summary = evaluate(model, args)
    training = elapsed - periodic.eval_time
    summary.update(steps=model.num_timesteps, wall_time_s=elapsed,
                   agent_steps_per_s=remaining / training if training > 0 else 0.0,
                   time_s=model.timing(periodic.eval_time))
    atomic_write_text(folder / "summary.json", json.dumps(summary, indent=2))
    if (folder / "eval.csv").exists():
        plot_curve(folder / "eval.csv", folder / "eval_curve.png")
    print(json.dumps(summary))
    return folder


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("tensorboard not installed: no TensorBoard logs (pip install -e '.[train]')")
        return False
    return True


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return os.environ.get("CI") is None


if __name__ == "__main__":
    main()
