"""Frames of the environment: RGB arrays in 2-D and 3-D, and episodes written as GIFs."""

import numpy as np

from auv_formation_env.environment import AUVFormationEnv


def test_rgb_array_render_and_gif(tmp_path):
    from auv_formation_env.visual.render import write_episode

    env = AUVFormationEnv("paper-homogeneous", render_mode="rgb_array")
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(3):
        env.step({a: np.zeros(3) for a in env.agents})
        frames.append(env.render())
    assert frames[0].ndim == 3 and frames[0].shape[2] == 3 and frames[0].dtype == np.uint8
    write_episode(frames, tmp_path / "episode.gif")
    assert (tmp_path / "episode.gif").read_bytes()[:3] == b"GIF"
    env.close()
    env3d = AUVFormationEnv("paper-homogeneous", render_mode="rgb_array", render_view="3d")
    env3d.reset(seed=0)
    env3d.step({a: np.zeros(3) for a in env3d.agents})
    frame = env3d.render()
    assert frame.shape[2] == 3 and frame.std() > 0
    env3d.close()


def test_each_environment_keeps_its_own_figure_and_close_frees_it():
    import matplotlib.pyplot as plt

    before = len(plt.get_fignums())
    a = AUVFormationEnv("paper-homogeneous", render_mode="rgb_array")
    b = AUVFormationEnv("paper-homogeneous", render_mode="rgb_array", render_view="3d")
    a.reset(seed=0)
    b.reset(seed=0)
    top, side = a.render(), b.render()
    assert len(plt.get_fignums()) == before + 2 and top.shape == side.shape
    a.close()
    assert len(plt.get_fignums()) == before + 1
    np.testing.assert_array_equal(b.render(), side)  # b's figure is untouched by a's close
    b.close()
    assert len(plt.get_fignums()) == before


def test_episode_figures_draw_the_leader_unlike_every_follower(tmp_path, monkeypatch):
    """``simulate``'s figures: the leader's line shares no colour with a follower's (the colour
    cycle's fourth entry was the leader's red) in the top view, the 3-D view and the states."""
    from matplotlib.colors import to_rgba

    from auv_formation_env.app.simulation import run_episode
    from auv_formation_env.baselines import make_policy
    from auv_formation_env.visual import episode_plots

    figures = []
    monkeypatch.setattr(episode_plots, "_save", lambda fig, path: figures.append(fig) or path)
    env = AUVFormationEnv("paper-homogeneous", duration=1.0)
    policy = make_policy("predictor", slots=env.scenario.neighbour_slots)
    episode_plots.episode_figures(run_episode(env, policy, 0), tmp_path, "test")
    top, view_3d, states = figures[:3]
    for axes in (top.axes[0], view_3d.axes[0]):
        lines = axes.get_lines()
        leader = [line for line in lines if line.get_label() == "leader"]
        assert len(leader) == 1 and len(lines) == 5  # the leader and four followers
        followers = [to_rgba(line.get_color()) for line in lines if line is not leader[0]]
        assert to_rgba(leader[0].get_color()) not in followers
    for axes in states.axes[:6]:  # positions and velocities: the leader's line is the last
        *followers, leader_line = axes.get_lines()
        assert to_rgba(leader_line.get_color()) not in [to_rgba(f.get_color()) for f in followers]
