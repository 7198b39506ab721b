"""A trained model is checked against the environment's action space when it loads: a
two-dimensional or discrete model is one line, exit 2, before any file is written."""

from __future__ import annotations

import numpy as np
import pytest

from auv_formation_env.app.cli import main
from auv_formation_env.app.evaluation import runner

ARGS = ["--scenarios", "paper-homogeneous", "--delays", "0", "--topologies", "paper",
        "--seeds", "1", "--duration", "1", "--no-progress", "--workers", "1"]


@pytest.mark.parametrize("action", ["box2", "discrete"])
def test_a_model_of_another_action_space_is_refused_at_load(action, tmp_path, capsys,
                                                            monkeypatch):
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    class Other(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (107,), np.float32)  # the paper graph's length
        action_space = (gym.spaces.Box(-1, 1, (2,), np.float32) if action == "box2"
                        else gym.spaces.Discrete(3))

    path = tmp_path / action / "model.zip"
    path.parent.mkdir()
    sb3.PPO("MlpPolicy", Other(), n_steps=8, batch_size=8, device="cpu").save(str(path))
    ran: list = []
    monkeypatch.setattr(runner, "run_unit", lambda jobs, *a: ran.extend(jobs))
    out = tmp_path / "x"
    assert main(["evaluate", *ARGS, "--policies", f"ppo:{path}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    shown = "Box(-1.0, 1.0, (2,), float32)" if action == "box2" else "Discrete(3)"
    assert f"acts in {shown}; allowed: a model whose action space is a Box of shape (3,)" in err
    assert err.count("\n") == 1
    assert not out.exists() and ran == []
