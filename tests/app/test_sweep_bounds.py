"""A sweep's size is bounded before anything is made, and its jobs are made as needed."""

from __future__ import annotations

import types

import pytest

from auv_formation_env.app.evaluation import sweep as sweeps
from auv_formation_env.app.evaluation.sweep import MAX_JOBS, Sweep
from auv_formation_env.validation import InputError


class Unlisted:
    """A sequence of seeds that may be measured but never listed."""

    def __init__(self, length: int):
        self.length = length

    def __len__(self) -> int:
        return self.length

    def __iter__(self):
        raise AssertionError("the seeds were listed before the size was checked")


def one_cell(seeds) -> Sweep:
    return Sweep(policies=("zero",), scenarios=("paper-homogeneous",), delays=(0.0,),
                 topologies=("paper",), seeds=seeds)


def test_a_sweep_past_the_bound_is_refused_from_its_lengths_alone():
    with pytest.raises(InputError, match=r"^sweep: got 100,000,000 episodes \(1 policies x 1 "
                                         r"scenarios x 1 delays x 1 topologies x 100,000,000 "
                                         r"seeds\); allowed: at most MAX_JOBS = 1,000,000"):
        one_cell(Unlisted(10**8))
    with pytest.raises(InputError, match=r"^sweep: got 420,000,000 episodes \(7 policies"):
        Sweep(seeds=range(2_000_000))  # the default 210 cells


def test_the_bound_itself_is_allowed_and_its_jobs_are_made_as_needed():
    edge = one_cell(range(MAX_JOBS))
    assert edge.size == MAX_JOBS
    jobs = edge.iter_jobs()
    assert isinstance(jobs, types.GeneratorType)
    first = next(jobs)
    assert first["seed"] == 0 and first["job"] == "zero|paper-homogeneous|paper|tau=0|seed=0"
    assert next(jobs)["seed"] == 1
    with pytest.raises(InputError, match=r"^sweep: got 1,000,001 episodes"):
        one_cell(range(MAX_JOBS + 1))
    assert one_cell(range(3)).jobs() == one_cell((0, 1, 2)).jobs()


@pytest.mark.parametrize("seeds", [(2**64,), (2**63,), (-1,), range(-2, 3), "0123"])
def test_seeds_are_numpy_seeds(seeds):
    with pytest.raises(InputError, match=r"^seeds: got .*; allowed: "):
        one_cell(seeds)
    assert sweeps.SEED_BOUND == 2**63
