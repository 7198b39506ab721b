"""Client fixes of issue 24: terminal infos that survive SuperSuit's vector wrappers, one type for
``ended_by``, the VecEnv's ``render_fps``, and attribute calls answered by each world's own
process, run once per object that holds the worlds named."""

import numpy as np
import pytest

import auv_formation_env as afe
from auv_formation_env.environment import ENDINGS

SHORT = {"duration": 1.0}  # 20 steps an episode


def direct_ends(seed: int, episodes: int, actions: np.ndarray) -> list[dict]:
    """How each of a ParallelEnv's episodes ended, played directly."""
    env = afe.parallel_env("paper-homogeneous", **SHORT)
    env.reset(seed=seed)
    ends, t = [], 0
    while len(ends) < episodes:
        _, _, term, trunc, infos = env.step(dict(zip(env.agents, actions[t], strict=True)))
        t += 1
        if any(term.values()) or any(trunc.values()):
            ends.append({a: infos[a] for a in env.possible_agents})
            env.reset()
    return ends


def test_supersuit_vector_wrappers_deliver_each_episode_end():
    ss = pytest.importorskip("supersuit", reason="supersuit is not installed")
    env = afe.parallel_env("paper-homogeneous", **SHORT)
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 1, num_cpus=0,
                                 base_class="stable_baselines3")
    venv.venv.reset(seed=5)  # SuperSuit's SB3 wrapper cannot seed (its ConcatVecEnv can)
    actions = np.random.default_rng(0).uniform(-1, 1, (45, 4, 3)).astype(np.float32)
    seen = []
    for a in actions:
        _, _, dones, infos = venv.step(a)
        if dones.all():
            seen.append(infos)
    expected = direct_ends(5, 2, actions)
    assert len(seen) == 2
    for infos, end in zip(seen, expected, strict=True):
        for k, agent in enumerate(env.possible_agents):
            info = infos[k]
            assert "terminal_observation" in info
            assert info["ended_by"] == 0  # SuperSuit merged the reset's infos over the step's
            assert ENDINGS[info["final_ended_by"]] == "horizon"
            assert info["final_ended_by"] == end[agent]["ended_by"]
            assert info["final_end_time"] == end[agent]["end_time"] == 1.0
            assert info["final_steps"] == end[agent]["steps"] == 20
            assert info["final_formation_error"] == end[agent]["formation_error"] > 0


def test_final_entries_hold_the_last_end_from_its_step_through_the_reset():
    env = afe.parallel_env("paper-homogeneous", **SHORT)
    _, infos = env.reset(seed=0)
    assert [infos["follower_0"][k] for k in ("final_ended_by", "final_end_time", "final_steps",
                                             "final_formation_error")] == [0, -1.0, 0, -1.0]
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(3) for a in env.agents})
    last = infos["follower_2"]
    assert (last["final_ended_by"], last["final_steps"]) == (last["ended_by"], last["steps"])
    assert last["final_formation_error"] == last["formation_error"]
    _, reset_infos = env.reset()
    assert reset_infos["follower_2"]["final_formation_error"] == last["formation_error"]
    assert reset_infos["follower_2"]["ended_by"] == 0 and reset_infos["follower_2"]["steps"] == 0


def test_the_vec_env_plays_video_at_simulation_speed():
    pytest.importorskip("stable_baselines3")
    from auv_formation_env.vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=2, dt=0.1)
    assert venv.metadata["render_fps"] == 10.0  # one frame a control step: 1 s plays in 1 s
    assert make_vec_env("paper-homogeneous", n_envs=1).metadata["render_fps"] == 20.0


def test_vec_video_recorder_writes_an_mp4_with_the_video_extra(tmp_path):
    """SB3's VecVideoRecorder over the VecEnv, with the ``video`` extra (moviepy): an MP4 whose
    frames are the worlds' tiles, at the simulation's rate."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("moviepy", reason="moviepy is not installed (the video extra)")
    from stable_baselines3.common.vec_env import VecVideoRecorder

    from auv_formation_env.vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=2, seed=0, render_mode="rgb_array", dt=0.1)
    recorder = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0,
                                video_length=10, name_prefix="formation")
    recorder.reset()
    for _ in range(12):
        recorder.step(np.zeros((8, 3), dtype=np.float32))
    recorder.close()
    videos = sorted(tmp_path.glob("formation*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
    try:
        from moviepy import VideoFileClip
    except ImportError:  # moviepy 1.x
        from moviepy.editor import VideoFileClip

    with VideoFileClip(str(videos[0])) as clip:
        assert clip.fps == 10 and clip.duration == pytest.approx(1.0, abs=0.15)
        height, width = clip.size[1], clip.size[0]
    frame = venv.get_images()[0]
    assert (height, width) == (2 * frame.shape[0], frame.shape[1])  # two worlds, tiled


def test_in_process_env_method_runs_once_for_the_worlds_it_names():
    pytest.importorskip("stable_baselines3")
    from auv_formation_env.vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=3, seed=1)
    calls = []
    venv.count = lambda tag: calls.append(tag) or len(calls)
    answers = venv.env_method("count", "x", indices=[0, 1, 5, 11])  # agents of 3 worlds
    assert calls == ["x"] and answers == [1, 1, 1, 1]
    assert venv.env_method("count", "y") == [2] * venv.num_envs and len(calls) == 2


@pytest.mark.slow
def test_subprocess_get_attr_and_env_method_answer_from_the_worlds_process():
    pytest.importorskip("stable_baselines3")
    from auv_formation_env.subproc_vector import make_subproc_vec_env

    venv = make_subproc_vec_env("paper-homogeneous", n_procs=2, worlds_per_proc=2, seed=7)
    try:
        venv.reset()
        venv.step(np.random.default_rng(0).uniform(-1, 1, (venv.num_envs, 3)))
        errors = venv.get_attr("last_formation_error")  # each process: its own 8 sub-envs
        assert len(errors) == venv.num_envs
        np.testing.assert_array_equal(errors[0], errors[7])
        assert not np.array_equal(errors[0], errors[8])  # sub-env 8: world 2, process 1
        conditions = venv.env_method("episode_conditions", indices=[1, 9, 13])
        assert [c[0]["seed"] for c in conditions] == [7, 9, 9]  # process 0: 7, 8; 1: 9, 10
        assert venv.get_attr("n_worlds", indices=3) == [2]
        assert venv.metadata["render_fps"] == 20.0
    finally:
        venv.close()


def test_a_float32_parallel_env_plays_the_float64_episode_cast():
    from pettingzoo.test import parallel_api_test

    from auv_formation_env.task.observation import as_float32
    from auv_formation_env.validation import InputError

    wide = afe.parallel_env("paper-homogeneous", **SHORT)
    narrow = afe.parallel_env("paper-homogeneous", observation_dtype="float32", **SHORT)
    assert narrow.observation_space("follower_0").dtype == np.float32
    a, _ = wide.reset(seed=2)
    b, _ = narrow.reset(seed=2)
    actions = np.random.default_rng(3).uniform(-1, 1, (5, 4, 3))
    for t in range(6):
        for agent in wide.possible_agents:
            assert b[agent].dtype == np.float32
            np.testing.assert_array_equal(b[agent], as_float32(a[agent]))
        if t < 5:
            step = dict(zip(wide.agents, actions[t], strict=True))
            a, b = wide.step(step)[0], narrow.step(step)[0]
    parallel_api_test(afe.parallel_env("paper-homogeneous", observation_dtype=np.float32,
                                       **SHORT), num_cycles=30)
    with pytest.raises(InputError, match=r"^observation_dtype: got 'int8'; allowed: float64 "
                                         r"or float32$"):
        afe.parallel_env("paper-homogeneous", observation_dtype="int8")
