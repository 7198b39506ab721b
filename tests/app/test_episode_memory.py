"""The memory estimate of a batch of episodes (channel history, step arrays, the episode record
and the reference table) holds against measured growth, and sweeps are cut to fit its bound."""

from __future__ import annotations

import tracemalloc

import pytest

from auv_formation_env.app.cli import main
from auv_formation_env.app.evaluation.sweep import MAX_BATCH, Sweep, memory_caps, units
from auv_formation_env.app.simulation import (
    batch_bytes,
    check_episode_memory,
    episode_bytes,
    most_worlds,
    run_episodes,
)
from auv_formation_env.baselines import build_policy
from auv_formation_env.task.scenario import get_scenario
from auv_formation_env.validation import InputError


def _peak(scenario, policy, seeds) -> int:
    tracemalloc.start()
    try:
        episodes = run_episodes(scenario, policy, seeds)
        assert episodes[0].steps == scenario.max_steps
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("delay", ["short", "long"])
def test_measured_growth_stays_within_the_estimate(delay, monkeypatch):
    """tracemalloc counts every numpy array made outside compiled kernels (the record, the
    channel's rings, the reference table). Between episodes of 100 s and 200 s (a delay of 0.1 s,
    or three quarters of the episode) the peak of a batch of 3 grows by no more than the estimate
    does, and by at least 80 % of it (measured 0.95 and 0.85 of it here)."""
    monkeypatch.setenv("AUV_FORMATION_BACKEND", "numba")  # the default; fast under tracemalloc

    def scenario(duration):
        tau = 0.1 if delay == "short" else 0.75 * duration
        return get_scenario("paper-homogeneous", duration=duration,
                            delay={"kind": "constant", "tau": tau})

    short, long = scenario(100.0), scenario(200.0)
    policy = build_policy("zero", short)
    run_episodes(short, policy, [0, 1, 2])  # once untraced: one-time caches are not growth
    growth = -_peak(short, policy, [0, 1, 2])
    growth += _peak(long, policy, [0, 1, 2])
    estimated = batch_bytes(long, 3) - batch_bytes(short, 3)
    assert 0.8 * estimated <= growth <= estimated, (growth, estimated)


def test_the_bound_admits_its_edge_and_refuses_one_world_more(monkeypatch):
    scenario = get_scenario("paper-homogeneous", duration=600.0,
                            delay={"kind": "constant", "tau": 400.0})
    fits = 5
    monkeypatch.setenv("AUV_FORMATION_BATCH_GIB", repr(batch_bytes(scenario, fits) / 2**30))
    assert most_worlds(scenario) == fits
    check_episode_memory(scenario, fits)
    with pytest.raises(InputError, match=r"^duration: got 600 s at dt 0\.05 s with a delay bound "
                                         r"of 400 s: 6 episodes of .* GiB each"):
        check_episode_memory(scenario, fits + 1)
    sweep = Sweep(policies=("zero",), scenarios=("paper-homogeneous",), delays=(400.0,),
                  topologies=("paper",), seeds=range(12), duration=600.0)
    caps = memory_caps(sweep)
    assert caps == {"paper-homogeneous": fits}
    assert [len(u) for u in units(sweep.jobs(), caps)] == [5, 5, 2]
    assert [len(u) for u in units(sweep.jobs())] == [12]  # MAX_BATCH alone
    assert MAX_BATCH >= 12


def test_a_sweep_whose_one_world_passes_the_bound_is_refused_before_files(tmp_path, capsys,
                                                                          monkeypatch):
    scenario = get_scenario("paper-homogeneous", duration=600.0)
    monkeypatch.setenv("AUV_FORMATION_BATCH_GIB", repr(episode_bytes(scenario) / 2 / 2**30))
    out = tmp_path / "x"
    assert main(["evaluate", "--policies", "zero", "--scenarios", "paper-homogeneous",
                 "--delays", "0", "--topologies", "paper", "--seeds", "1", "--duration", "600",
                 "--no-progress", "--workers", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "duration: got 600 s at dt 0.05 s with a delay bound of 0 s: 1 episode of" in err
    assert err.count("\n") == 1 and not out.exists()
