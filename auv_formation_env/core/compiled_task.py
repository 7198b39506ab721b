"""The task on the ``numba`` backend: :class:`~.task.Task` with its observation and its outcome
(metrics, the stateless reward terms, termination) done by one compiled call each
(:mod:`.compiled_observation`, :func:`~auv_formation_env.kernels.metrics.outcome`); the same
values, bit for bit. The stateful reward terms are the reference's own code on both backends,
added after the compiled sum in the reference's order (so the totals agree to the bit)."""

from __future__ import annotations

import numpy as np

from ..kernels import metrics
from ..task.observation import fill_blocks
from ..task.reward import PAIRWISE_LIMIT, StepMetrics
from ..task.terms import OUTCOME_KERNEL, REWARD_TERMS, TermStep
from ..validation import InputError
from . import compiled_observation
from .task import METRIC_ROWS, Outcome, Task


class CompiledTask(Task):
    """See the module docstring. The terms whose compiled form is the outcome kernel
    (:data:`~..task.terms.OUTCOME_KERNEL`) must lead the registry, in the kernel's order
    (:data:`~..kernels.metrics.TERMS`); every other term runs its numpy form after it."""

    def __init__(self, scenario, worlds, agent_nodes, backend="numba",
                 observation_dtype=np.float64):
        super().__init__(scenario, worlds, agent_nodes, backend, observation_dtype)
        s = scenario
        kernel = tuple(t for t in self.terms if REWARD_TERMS.forms(t).compiled == OUTCOME_KERNEL)
        if self.terms[:len(kernel)] != metrics.TERMS:
            raise InputError(f"reward terms: got {self.terms}; allowed: the compiled outcome's "
                             f"terms {metrics.TERMS} first, in that order (a built-in term "
                             "cannot be replaced: register a term of another name)")
        for name in self.terms[len(kernel):]:
            REWARD_TERMS.resolve(name, backend)  # says once that it runs its numpy form
        self._kernel_terms = len(kernel)
        self._rest = self._terms[len(kernel):]
        # Skipped only when every such term is stateful of weight 0 (v1's: rows of zeros, as the
        # reference's); a stateless one runs whatever its weight (-0.0 * x is the reference's).
        self._active = any(term.weight != 0.0 or not term.stateful for _, term in self._rest)
        self._weights = np.array([s.rewards.weight(t) for t in kernel], dtype=float)
        settings = {"collision_distance": s.collision_distance,
                    "near_miss_distance": s.near_miss_distance,
                    "success_threshold": s.success_threshold, "region_radius": s.region_radius,
                    "terminate_on_collision": float(s.terminate_on_collision),
                    "max_steps": s.max_steps, "pairwise_limit": PAIRWISE_LIMIT}
        self._settings = np.array([settings[k] for k in metrics.SETTINGS], dtype=float)
        self._agent_nodes = np.ascontiguousarray(agent_nodes, dtype=np.int64)
        self._metrics_row = self.row(METRIC_ROWS[0])
        self._distance_to_leader = self.row("distance_to_leader")

    def observe(self, snapshot) -> np.ndarray:
        """The own block and slots in one compiled call, then the appended blocks (their
        numpy forms: no block has a compiled one)."""
        observation = compiled_observation.build_observation(self.layout, snapshot, self.slots,
                                                             self.observation_dtype)
        if self._blocks:
            fill_blocks(observation, self.layout, self._blocks, snapshot)
        return observation

    def outcome(self, snapshot, actions: np.ndarray) -> Outcome:
        """:meth:`Task.outcome` in one compiled call, then the terms without a compiled form
        (none of weight other than 0 in v1); the arrays are new each step (a step's result may
        be kept), the constants are not."""
        worlds, agents = self.worlds, len(self.agent_nodes)
        block = np.empty((len(self.block_rows), worlds, agents))
        collision = np.empty((worlds, agents), dtype=bool)
        terminated, truncated = np.empty(worlds, dtype=bool), np.empty(worlds, dtype=bool)
        ended = metrics.outcome(
            snapshot.node_position, snapshot.node_offset, snapshot.agent_position,
            snapshot.agent_velocity, snapshot.agent_offset, snapshot.reference_position,
            snapshot.reference_velocity, snapshot.link_receivers, snapshot.link_senders,
            snapshot.link_weights, self._agent_nodes, snapshot.ticks, actions, self._weights,
            self._settings, block, self._metrics_row, collision, terminated, truncated)
        if self._active:
            self._add_numpy_terms(block, snapshot, actions)
        else:  # v1: the other rows hold 0 and the total is the kernel's sum
            block[self._kernel_terms:self._metrics_row] = 0.0
        ended_by = self._running
        if ended:
            ended_by = self._ended_by(terminated, truncated, *self._lost_and_collided(
                block[self._distance_to_leader], collision))
        return Outcome(block[-1], collision, terminated, truncated, ended_by, block)

    def _add_numpy_terms(self, block, snapshot, actions) -> None:
        """The terms without a compiled form into their rows and the total, after the
        kernel's sum and in registration order (so the sums are the reference's, bit for
        bit)."""
        row = self._metrics_row
        step = TermStep(StepMetrics(*block[row:row + len(METRIC_ROWS)]), actions,
                        self.scenario, snapshot.ticks <= 1)
        values = self._term_values(step, self._rest)
        for (k, _), value in zip(self._rest, values, strict=True):
            block[k] = value
            block[-1] += value
