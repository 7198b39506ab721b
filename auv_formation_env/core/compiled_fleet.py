"""Fleets on the ``numba`` backend: the reference fleets (:mod:`auv_formation_env.core.fleet`) with
their per-step work done by one compiled call (:mod:`auv_formation_env.kernels`).

A compiled step also produces the broadcast position and velocity and the attitude block, so
``position_velocity`` and ``attitude`` of the state it returned are read back, not recomputed;
``initial_state`` (an episode start writes states in place) forgets them.
"""

from __future__ import annotations

import numpy as np

from ..backend import threads
from ..dynamics import delayed_nonlinear, double_integrator, fossen6dof, kinematic
from ..dynamics.integrate import POSITION_BOUND, SPEED_BOUND, check_finite
from ..kernels.action_check import clip_finite
from ..task.actions import LEAD_TIME, VELOCITY_TIME_CONSTANT
from ..task.observation import ATTITUDE, POSITION_VELOCITY
from .fleet import (
    DelayedNonlinearFleet,
    DoubleIntegratorFleet,
    Fossen6DofFleet,
    KinematicFleet,
    raise_not_finite,
)
from .fleet import check_actions as reference_check_actions


def check_actions(actions: np.ndarray, agent_names: list[str] | None = None) -> np.ndarray:
    """:func:`~.fleet.check_actions` in one compiled pass over ``(worlds, agents, 3)``
    actions (other shapes take the reference's path)."""
    if np.ndim(actions) != 3:
        return reference_check_actions(actions, agent_names)
    actions = np.ascontiguousarray(actions, dtype=float)
    clipped = np.empty_like(actions)
    bad = clip_finite(actions, clipped)
    if bad < 0:
        return clipped
    finite = np.ones(actions.shape[:2], dtype=bool)
    finite.flat[bad] = False
    raise_not_finite(actions, finite, agent_names)


class _CompiledOutputs:
    """What every compiled fleet shares: its step writes the outputs (position-velocity and
    attitude) beside the new state, and they are kept for exactly that state."""

    _cache: tuple | None = None
    #: How closely a whole episode agrees with the reference fleet's (relative and absolute;
    #: 0: bit for bit). The agreement tests hold every compiled fleet to its own figure.
    agreement: float = 0.0

    def initial_state(self, positions, heading, speed):
        self._cache = None
        return super().initial_state(positions, heading, speed)

    @staticmethod
    def _buffers(state, actions):
        """Contiguous inputs and fresh outputs: the new state, position-velocity and attitude."""
        state = np.ascontiguousarray(state, dtype=float)
        lead = state.shape[:-1]
        return (state, np.ascontiguousarray(actions, dtype=float), np.empty_like(state),
                np.empty((*lead, POSITION_VELOCITY.size)), np.empty((*lead, ATTITUDE.size)))

    def _outputs(self, state):
        if self._cache is None or self._cache[0] is not state:
            state = np.ascontiguousarray(state, dtype=float)
            lead = state.shape[:-1]
            pv = np.empty((*lead, POSITION_VELOCITY.size))
            attitude = np.empty((*lead, ATTITUDE.size))
            self._compute_outputs(state, pv, attitude)
            self._cache = (state, pv, attitude)
        return self._cache

    def position_velocity(self, state):
        return self._outputs(state)[1]

    def attitude(self, state, pv):
        return self._outputs(state)[2]


class CompiledFossen6DofFleet(_CompiledOutputs, Fossen6DofFleet):
    """:class:`~auv_formation_env.core.fleet.Fossen6DofFleet` through ``kernels.torpedo_step``;
    within 1e-9 of it over an episode (its atan2, exp and asin are the kernels' own,
    ``kernels/vmath.py``, and differ from numpy's SIMD loops in the last bit of a few values)."""

    agreement = 1e-9

    def __init__(self, scenario, batch):
        super().__init__(scenario, batch)
        from ..kernels import torpedo_derivative, torpedo_step

        self._kernel = torpedo_step
        self._packed = torpedo_derivative.pack(self.params)
        self._gains = torpedo_step.pack_gains(self.gains)
        s = scenario
        self._settings = np.array([s.max_speed, np.radians(s.max_yaw_rate_deg),
                                   s.max_heave_rate, s.max_acceleration, LEAD_TIME, s.dt])
        self._level = {"actuator": torpedo_step.ACTUATOR, "velocity": torpedo_step.VELOCITY,
                       "acceleration": torpedo_step.ACCELERATION}[s.action_level]
        self._cache: tuple | None = None
        self._step = torpedo_step.step
        count = threads()
        if count > 1:  # worlds in parallel; the default (one thread) never starts a pool
            import numba

            numba.set_num_threads(min(count, numba.config.NUMBA_NUM_THREADS))
            self._step = torpedo_step.step_parallel

    def step(self, state, actions, pv):
        state, actions, new, pv_out, attitude = self._buffers(state, actions)
        c, mrb, minv, current = self._packed
        bad = self._step(state, actions, self._level, c, mrb, minv, current, self._gains,
                         self._settings, int(self.scenario.substeps), fossen6dof.BOUNDS, new,
                         pv_out, attitude)
        if bad:
            check_finite(new[..., : fossen6dof.STATE.size], "state", fossen6dof.BOUNDS)
        self._cache = (new, pv_out, attitude)
        return new

    def _compute_outputs(self, state, pv, attitude):
        self._kernel.outputs_all(state, pv, attitude)


class _CompiledPointFleet(_CompiledOutputs):
    """The double integrator and kinematic fleets through ``kernels.point``."""

    _model: int
    #: Which of the point kernel's models (``kernels.point.MODELS``) this fleet is.
    kernel_model: str
    _bounds: np.ndarray

    def _setup(self):
        from ..kernels import point

        s = self.scenario
        self._kernel = point
        self._level = point.ACCELERATION if s.action_level == "acceleration" else point.VELOCITY
        settings = {"max_acceleration": s.max_acceleration, "max_speed": s.max_speed,
                    "max_yaw_rate": np.radians(s.max_yaw_rate_deg),
                    "max_heave_rate": s.max_heave_rate,
                    "velocity_time_constant": VELOCITY_TIME_CONSTANT, "dt": s.dt,
                    "delayed_step": s.dt / s.substeps}
        self._settings = np.array([settings[k] for k in point.SETTINGS])
        self._model = point.model_id(self.kernel_model)
        params = getattr(self, "params", None)
        if isinstance(params, kinematic.KinematicParams):
            self._params = point.pack_kinematic(params, self.n)
        elif params is not None:  # Eq. 29: damping, A, B, lag per vehicle
            self._params = np.ascontiguousarray(np.stack(
                [getattr(params, f) for f in point.DELAYED_FIELDS], axis=1), dtype=float)
            self._settings[point.S_DELAYED_STEP] = params.step
        else:
            self._params = np.zeros((self.n, len(point.KINEMATIC_FIELDS)))
        self._cache = None

    def step(self, state, actions, pv):
        state, actions, new, pv_out, attitude = self._buffers(state, actions)
        bad = self._kernel.step(self._model, state, actions, self._level, self._params,
                                self._settings, int(self.scenario.substeps), self._bounds, new,
                                pv_out, attitude)
        if bad:
            check_finite(new, "state", self._bounds)
        self._cache = (new, pv_out, attitude)
        return new

    def _compute_outputs(self, state, pv, attitude):
        self._kernel.outputs_all(self._model, state, self._params, pv, attitude)


class CompiledDoubleIntegratorFleet(_CompiledPointFleet, DoubleIntegratorFleet):
    kernel_model, _bounds = "double_integrator", double_integrator.BOUNDS

    def __init__(self, scenario, batch):
        DoubleIntegratorFleet.__init__(self, scenario, batch)
        self._setup()


class CompiledKinematicFleet(_CompiledPointFleet, KinematicFleet):
    kernel_model, _bounds = "kinematic", kinematic.BOUNDS

    def __init__(self, scenario, batch):
        KinematicFleet.__init__(self, scenario, batch)
        self._setup()


class CompiledDelayedNonlinearFleet(_CompiledPointFleet, DelayedNonlinearFleet):
    """Eq. 29 through ``kernels.point``; within 1e-9 of the reference over an episode (its
    tanh is libm's, numpy's its own SIMD loop)."""

    agreement = 1e-9
    kernel_model = "delayed_nonlinear"

    def __init__(self, scenario, batch):
        DelayedNonlinearFleet.__init__(self, scenario, batch)
        self._bounds = np.full(self.state_dim, SPEED_BOUND)  # as delayed_nonlinear.step's
        self._bounds[delayed_nonlinear.STATE_HEAD.slice("position")] = POSITION_BOUND
        self._setup()
