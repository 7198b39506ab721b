"""train/ppo.py runs as a script, writes its run folder, and resumes from its checkpoints."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

SCRIPT = Path(__file__).resolve().parents[2] / "train" / "ppo.py"


def run(tmp_path, *extra):
    root = str(SCRIPT.parents[1])  # this checkout's package, not an installed one
    env = {**os.environ, "CI": "1",
           "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--total-timesteps", "512", "--n-envs", "2",
         "--n-steps", "64", "--batch-size", "256", "--n-epochs", "1", "--eval-every", "256",
         "--checkpoint-every", "256", "--eval-seeds", "1", "--duration", "5",
         "--out", str(tmp_path), *extra],
        capture_output=True, text=True, env=env, timeout=600, check=True,
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_short_training_run_writes_its_folder_and_resumes(tmp_path):
    summary = run(tmp_path, "--no-heldout-curve")
    folder = tmp_path / "paper-random-delay__ppo__seed0"
    for name in ("args.json", "model.zip", "model.pkl", "eval.csv", "summary.json"):
        assert (folder / name).exists(), name
    assert sorted(p.name for p in (folder / "checkpoints").glob("*.zip")) == [
        "step_000000000256.zip", "step_000000000512.zip"]
    assert any((folder / "tb").rglob("events.out.tfevents.*"))
    assert summary["steps"] == 512 and summary["formation_error_rms"] >= 0
    assert set(summary["time_s"]) == {"environment", "rollout_policy_and_buffer", "optimisation",
                                      "evaluation"}
    assert summary["agent_steps_per_s"] > 0
    resumed = run(tmp_path, "--resume", "--total-timesteps", "1024", "--no-heldout-curve")
    assert resumed["steps"] == 1024  # continued from 512: one more rollout of 64 x 8 steps

    # The saved model runs wherever a policy name is accepted, as ppo:PATH: here, evaluate.
    from auv_formation_env.app.cli import main

    out = tmp_path / "evaluation"
    assert main(["evaluate", "--scenarios", "paper-homogeneous", "--policies",
                 f"ppo:{folder / 'model.zip'}", "zero", "--delays",
                 "0.5", "--topologies", "paper", "--seeds", "2", "--duration", "3",
                 "--out", str(out), "--no-progress"]) == 0
    rows = (out / "episodes.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2 and rows[1].startswith("ppo:")


def test_generalist_run_mixes_team_sizes_and_plots_the_held_out_curve(tmp_path):
    """--randomise --teams: one set policy over teams of 2 and 3 followers, random graphs,
    delays and losses; the held-out curve lands in eval.csv and eval_curve.png, and the model
    acts at another K through ppo:PATH."""
    import numpy as np

    summary = run(tmp_path, "--randomise", "--teams", "2", "3", "--n-envs", "1",
                  "--eval-every", "512", "--checkpoint-every", "512", "--scenario",
                  "paper-homogeneous")
    folder = tmp_path / "paper-homogeneous__ppo__seed0"
    header = (folder / "eval.csv").read_text().splitlines()[0].split(",")
    assert {"heldout_paper_0", "heldout_ring_0.5", "heldout_mean"} <= set(header)
    assert (folder / "eval_curve.png").read_bytes()[:4] == b"\x89PNG"
    assert summary["heldout_mean"] > 0
    args = json.loads((folder / "args.json").read_text())
    assert args["teams"] == [2, 3] and args["randomise"] is True

    from auv_formation_env.app.policies import resolve_policy

    policy = resolve_policy(f"ppo:{folder / 'model.zip'}", 4, 2.0)
    for k in (2, 4, 7):
        assert policy.predict(np.zeros((5, 19 + 22 * k)))[0].shape == (5, 3)


def test_bad_arguments_are_refused_naming_them():
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_ppo", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = script  # dataclasses look their module up there
    spec.loader.exec_module(script)
    for extra, fragment in ((["--policy", "cnn"], "policy: got 'cnn'"),
                            (["--policy", "mlp", "--teams", "3", "4"], "teams, shapes:"),
                            (["--teams", "0"], "teams: got [0]"),
                            (["--loss-max", "1.0"], "loss_max: got 1.0"),
                            (["--tau-max", "-1"], "tau_max: got -1.0")):
        with pytest.raises(ValueError, match=fragment.replace("[", "\\[")):
            script.check_args(script.parse_args(extra))


def test_bad_checkpoints_give_one_line_errors(tmp_path, capsys):
    from auv_formation_env.app.cli import main

    corrupt = tmp_path / "model.zip"
    corrupt.write_bytes(b"not a zip file")
    for policy, fragment in ((f"ppo:{tmp_path / 'missing.zip'}", "no model at"),
                             (f"ppo:{corrupt}", "cannot load"),
                             ("ppo-nonsense", "allowed: paper-consensus")):
        assert main(["simulate", "--policy", policy, "--duration", "1"]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1
    assert corrupt.read_bytes() == b"not a zip file"  # nothing already written is damaged


def test_help_lists_every_argument():
    out = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True,
                         text=True, check=True).stdout
    for flag in ("--scenario", "--curriculum", "--resume", "--torch-threads", "--eval-seeds"):
        assert flag in out


def test_shipped_policy_beats_random_and_zero_on_fixed_seeds():
    import numpy as np

    from auv_formation_env.app.policies import SHIPPED, resolve_policy
    from auv_formation_env.vector import make_vec_env

    if not SHIPPED["ppo-paper"].exists():
        pytest.skip("no shipped policy in this checkout")

    def rms_error(policy, seeds=3):
        env = make_vec_env("paper-random-delay", n_envs=1, seed=0, duration=20.0)
        errors = []
        for k in range(seeds):
            env.seed(10_000 + k)
            obs, trace = env.reset(), []
            while True:
                obs, _, done, _ = env.step(policy.predict(obs)[0])
                if done.all():
                    break
                trace.append(float(np.mean(env.last_formation_error)))
            quarter = np.array(trace[int(0.75 * len(trace)):])
            errors.append(np.sqrt(np.mean(quarter**2)))
        return float(np.mean(errors))

    ppo = rms_error(resolve_policy("ppo-paper", 4, 2.0))
    assert ppo < 0.8 * rms_error(resolve_policy("zero", 4, 2.0))
    assert ppo < 0.6 * rms_error(resolve_policy("random", 4, 2.0))


def test_shipped_policy_rejects_observations_of_another_layout():
    import numpy as np

    from auv_formation_env.app.policies import SHIPPED, resolve_policy

    if not SHIPPED["ppo-paper"].exists():
        pytest.skip("no shipped policy in this checkout")
    policy = resolve_policy("ppo-paper", 4, 2.0)
    with pytest.raises(ValueError, match="the length this model was trained on"):
        policy.predict(np.zeros((2, 101)))


def test_shipped_generalist_beats_random_and_eq16_on_unseen_graphs_and_team_sizes():
    """ppo-generalist on seeds and a team size it never trained on: the ring and a random graph
    of 8 followers (K = 8) at tau = 0.5 s, against random and Eq. 16 as printed."""
    import numpy as np

    from auv_formation_env.app.policies import SHIPPED, resolve_policy
    from auv_formation_env.vector import make_vec_env

    if not SHIPPED["ppo-generalist"].exists():
        pytest.skip("no shipped generalist in this checkout")

    def rms_error(name, **overrides):
        env = make_vec_env("paper-homogeneous", n_envs=2, seed=0, duration=20.0,
                           delay={"kind": "constant", "tau": 0.5}, **overrides)
        scenario = env.scenario
        policy = resolve_policy(name, scenario.neighbour_slots, scenario.max_acceleration,
                                scenario)
        env.seed(2000)
        obs, trace = env.reset(), []
        while True:
            obs, _, done, _ = env.step(policy.predict(obs)[0])
            if done.all():
                break
            trace.append(env.last_formation_error.reshape(2, -1).mean(axis=1))
        quarter = np.array(trace[int(0.75 * len(trace)):])
        return float(np.mean(np.sqrt(np.mean(quarter**2, axis=0))))

    for overrides in ({"topology": {"kind": "ring"}},
                      {"topology": {"kind": "random"}, "n_followers": 8, "neighbour_slots": 8}):
        learned = rms_error("ppo-generalist", **overrides)
        assert learned < rms_error("paper-consensus", **overrides)
        assert learned < 0.5 * rms_error("random", **overrides)


def test_shipped_remus_policy_beats_eq16_and_random_on_the_6dof_fleet():
    """ppo-remus on paper-remus (4 REMUS 100, tau = 0.5 s) on seeds it never trained on."""
    import numpy as np

    from auv_formation_env.app.policies import SHIPPED, resolve_policy
    from auv_formation_env.vector import make_vec_env

    if not SHIPPED["ppo-remus"].exists():
        pytest.skip("no shipped ppo-remus in this checkout")

    def rms_error(name):
        env = make_vec_env("paper-remus", n_envs=2, seed=0, duration=30.0)
        scenario = env.scenario
        policy = resolve_policy(name, scenario.neighbour_slots, scenario.max_acceleration,
                                scenario)
        env.seed(2000)
        obs, trace, state = env.reset(), [], None
        while True:
            actions, state = policy.predict(obs, state)
            obs, _, done, _ = env.step(actions)
            if done.all():
                break
            trace.append(env.last_formation_error.reshape(2, -1).mean(axis=1))
        quarter = np.array(trace[int(0.75 * len(trace)):])
        return float(np.mean(np.sqrt(np.mean(quarter**2, axis=0))))

    learned = rms_error("ppo-remus")
    assert learned < 0.5 * rms_error("paper-consensus")
    assert learned < 0.2 * rms_error("random")


def test_the_delay_curriculum_bounds_the_delays_every_world_draws():
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_ppo_curriculum", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = script
    spec.loader.exec_module(script)
    args = script.parse_args(["--randomise", "--teams", "2", "3", "--n-envs", "3"])
    venv = script.make_envs(args, args.n_envs, 0)
    for world in script.worlds_of(venv):
        script.set_curriculum(world, 1.5, 0.1)
    venv.reset()
    drawn = [c["delay"]["max_delay"] for part in venv.parts for c in part.episode_conditions()]
    assert len(drawn) == 6 and max(drawn) <= 0.15 + 1e-12 and max(drawn) > 0


def _load_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_ppo", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = script  # dataclasses look their module up there
    spec.loader.exec_module(script)
    return script


@pytest.mark.parametrize("shared", [True, False])
def test_value_warmup_trains_the_value_function_only(tmp_path, shared):
    """--init-from then --value-warmup past the run's end: every policy parameter (its extractor,
    head, action net and log-std) is bit for bit the source's, and the value head changes; with
    --no-share-extractor the value function's own extractor, copied from the policy's, learns
    too (a shared extractor is the policy's and stays)."""
    import torch
    from stable_baselines3.common.save_util import load_from_zip_file

    script = _load_script()
    common = ["--scenario", "paper-homogeneous", "--n-envs", "1", "--n-steps", "64",
              "--batch-size", "64", "--n-epochs", "2", "--duration", "3", "--eval-every",
              "100000", "--checkpoint-every", "100000", "--eval-seeds", "1",
              "--no-heldout-curve", "--no-progress", "--log-std-init", "-1.0"]
    source = script.main([*common, "--total-timesteps", "64", "--out", str(tmp_path / "a")])
    extra = [] if shared else ["--no-share-extractor"]
    tuned = script.main([*common, *extra, "--total-timesteps", "256", "--value-warmup", "10000",
                         "--init-from", str(source / "model.zip"), "--learning-rate", "1e-2",
                         "--out", str(tmp_path / "b")])
    before = load_from_zip_file(str(source / "model.zip"), device="cpu")[1]["policy"]
    after = load_from_zip_file(str(tuned / "model.zip"), device="cpu")[1]["policy"]
    policy = [k for k in before if k.startswith(("pi_features_extractor.", "mlp_extractor."
                                                 "policy_net.", "action_net."))]
    value = [k for k in before if k.startswith(("mlp_extractor.value_net.", "value_net."))]
    learned = [k for k in before if k.startswith("vf_features_extractor.")
               and not k.endswith("_scale")]
    assert policy and value and learned
    for key in policy:
        assert torch.equal(before[key], after[key]), key
    assert torch.equal(after["log_std"], torch.full((3,), -1.0))  # --log-std-init's, kept
    assert all(not torch.equal(before[k], after[k]) for k in value)
    moved = [not torch.equal(before[k], after[k]) for k in learned]
    assert all(moved) if not shared else not any(moved)


def test_ppo_options_are_refused_naming_them():
    script = _load_script()
    for extra, fragment in ((["--clip-range", "0"], "clip_range: got 0.0"),
                            (["--target-kl", "-1"], "target_kl: got -1.0"),
                            (["--train-overrides", "[1]"], "train_overrides: got '[1]'"),
                            (["--train-overrides", "{bad"], "train_overrides: got")):
        with pytest.raises(ValueError, match=fragment.replace("[", "\\[")):
            script.check_args(script.parse_args(extra))


def test_recipe_options_are_refused_naming_them():
    script = _load_script()
    for extra, fragment in ((["--reward-version", "7"], "reward_version: got 7"),
                            (["--shapes", "blob"], "shapes: got 'blob'"),
                            (["--spacing-low", "0"], "spacing_low, spacing_high: got 0.0"),
                            (["--control-period", "0.07"], "control_period: got 0.07"),
                            (["--pooling", "mean,median"], "pooling: got 'mean,median'"),
                            (["--gamma", "1.0"], "gamma: got 1.0"),
                            (["--policy", "mlp", "--shapes", "wedge,column"], "teams, shapes:")):
        with pytest.raises(ValueError, match=fragment.replace("[", "\\[")):
            script.check_args(script.parse_args(extra))


def test_training_parts_cover_teams_and_shapes_with_the_v2_reward_at_ppos_gamma():
    """--teams x --shapes: one VecEnv part per pair, each with its shape, a spacing drawn in
    the range, the v2 reward with its progress discount set to PPO's gamma, staggered starts;
    'random' draws offsets at least a spacing apart; the control period sub-steps the physics."""
    import numpy as np

    script = _load_script()
    args = script.parse_args(["--randomise", "--teams", "3", "5", "--shapes", "wedge,random",
                              "--n-envs", "2",
                              "--spacing-low", "4", "--spacing-high", "8", "--gamma", "0.98",
                              "--control-period", "0.1"])
    script.check_args(args)
    venv = script.make_envs(args, args.n_envs, 0)
    scenarios = [part.scenario for part in venv.parts]
    assert [s.n_followers for s in scenarios] == [3, 3, 5, 5]
    assert all(part.stagger for part in venv.parts)
    for s in scenarios:
        assert s.rewards.progress_discount == 0.98
        assert s.rewards.formation_progress == pytest.approx(50.0)
        assert s.rewards.action_rate == 0.05
        assert 4 <= s.formation.spacing <= 8
        assert (s.dt, s.substeps) == (0.1, 2)
    assert scenarios[0].formation.shape == "wedge" and not scenarios[0].formation.offsets
    offsets = np.asarray(scenarios[3].formation.offsets)
    assert offsets.shape == (5, 3)
    gaps = np.linalg.norm(offsets[:, None] - offsets[None], axis=-1) + np.eye(5) * 1e9
    assert gaps.min() >= scenarios[3].formation.spacing - 1e-9
    v1 = script.parse_args(["--reward-version", "1"])
    assert "rewards" not in script.training_overrides(v1)
