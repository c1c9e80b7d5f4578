"""Gymnasium environments on the core's plant: :class:`AuvEnv` (one vehicle) and
:class:`AuvVecEnv` (N vehicles stepped in one Rust call). Needs the ``gym`` extra
(``pip install auvftc[gym]``); ``import auvftc`` does not import gymnasium.

An episode is a scenario's plant with its thrusters (saturation, rate limits, dynamics),
faults, current and measurement noise, from t = 0. Per episode the scenario may be randomized
by dispersions (``auvftc.montecarlo``: ``Uniform``, ``Normal``, ``Choice`` on any field: fault
onsets and sizes, current, model factor ``uncertainty``, initial state ...): episode k draws a
run index from the environment's seeded generator and plays the Monte Carlo run of that index
(same scenario, same random streams as ``auvftc.monte_carlo`` would run).

- Action: normalized thrust commands a in [-1, 1]^m, u = (u_max + u_min)/2 + a (u_max − u_min)/2.
- Observation (float32): [e, z1, nu_hat, u_applied / u_scale] with e = η_meas − η_d (angles
  wrapped), z1 = η_meas − η_R (the reference model of Eq. 9), u_scale = max(|u_min|, u_max):
  what the vehicle measures, never the true state. With a sensor kit (``Scenario.sensors``)
  η_meas and ν̂ are the navigation filter's estimates; with perfect sensing η_meas is η with
  the scenario's ``eta_noise_std`` and ν̂ the true ν.
- Reward: :class:`RegionReward` (configurable; any callable with its signature).
- Terminated: the plant diverged (speed, position, pitch, numerical) or |e_i| > max_error_i;
  the reward then takes −terminal_penalty. Truncated: t ≥ episode_seconds. The step that
  ends an episode says why in ``info["reason"]`` (the divergence message, the DOF past
  max_error, or the truncation time).
"""

from __future__ import annotations

import json
from typing import Any, Callable, Dict, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _core
from .named import scenario_from
from .plant import VecPlant
from .scenario import Scenario


class RegionReward:
    """Reward on the region ε (per DOF, the scenario's metric region by default):

    r = inside_bonus · [|z1_i| ≤ ε_i for all i] − w_z1 · mean(min((z1/ε)², clip))
        − w_e · mean(min((e/ε)², clip)) − w_u · mean((u/u_scale)²)

    Called as ``reward(z1, e, u_norm, region)`` on batches (rows = environments); returns
    one reward per row.
    """

    def __init__(self, inside_bonus: float = 1.0, w_z1: float = 0.1, w_e: float = 0.0,
                 w_u: float = 0.01, clip: float = 100.0):
        self.inside_bonus = float(inside_bonus)
        self.w_z1, self.w_e, self.w_u, self.clip = float(w_z1), float(w_e), float(w_u), clip

    def __call__(self, z1: np.ndarray, e: np.ndarray, u_norm: np.ndarray,
                 region: np.ndarray) -> np.ndarray:
        nd = z1.shape[-1]
        q = np.square(z1 / region)
        r = self.inside_bonus * (q.max(axis=-1) <= 1.0)
        r -= (self.w_z1 / nd) * np.minimum(q, self.clip).sum(axis=-1)
        if self.w_e:
            r -= (self.w_e / nd) * np.minimum(np.square(e / region), self.clip).sum(axis=-1)
        if self.w_u:
            r -= (self.w_u / u_norm.shape[-1]) * np.square(u_norm).sum(axis=-1)
        return r


class _Engine:
    """N plants of one base scenario (+ dispersions) with the shared episode logic."""

    def __init__(self, scenario: Any, n: int, dispersions: Any, reward: Optional[Callable],
                 episode_seconds: Optional[float], max_error: Optional[Sequence[float]],
                 terminal_penalty: float, study_seed: int):
        from .montecarlo import dispersions_to_list

        self.base: Scenario = scenario_from(scenario)
        self.base_json = self.base.to_json()
        self.disp_json = json.dumps(dispersions_to_list(dispersions))
        self.randomized = bool(json.loads(self.disp_json))
        self.study_seed = int(study_seed)
        self.plants = VecPlant([self.base] * n)
        self.n = n
        nd, m = self.plants.n_dof, self.plants.n_thrusters
        self.n_dof, self.m = nd, m
        th = self.base.thrusters
        u_min, u_max = np.asarray(th.u_min, float), np.asarray(th.u_max, float)
        self.u_mid, self.u_half = (u_max + u_min) / 2, (u_max - u_min) / 2
        self.u_scale = np.maximum(np.abs(u_min), np.abs(u_max))
        self._mid, self._half = self.u_mid.tolist(), self.u_half.tolist()
        self._scale = self.u_scale.tolist()
        self.region = np.asarray(self.base.metric_region, dtype=float)
        self.reward = reward if reward is not None else RegionReward()
        self.t_end = float(episode_seconds if episode_seconds is not None
                           else self.base.t_final)
        default_err = [5.0, 5.0, 5.0, np.pi / 2, np.pi / 2, np.pi] if nd == 6 else [np.pi]
        self.max_error = np.asarray(max_error if max_error is not None else default_err,
                                    dtype=float)
        self.terminal_penalty = float(terminal_penalty)
        self.obs_dim = 3 * nd + m
        self.samples: list = [[] for _ in range(n)]

    def observe(self, i: int) -> np.ndarray:
        """Plant i's observation [e, z1, nu_hat, u_applied / u_scale] (float32, computed in the
        core)."""
        return self.plants._v.observe(i, self._scale)

    def reset_one(self, i: int, rng: np.random.Generator) -> np.ndarray:
        """New episode of plant i from generator `rng`; its observation (1-D)."""
        if not self.randomized:
            self.plants.reset(i, int(rng.integers(0, 2**62)))
            return self.observe(i)
        for _ in range(20):
            index = int(rng.integers(0, 2**62))
            js, samples = _core.monte_carlo_scenario(self.base_json, self.disp_json,
                                                     self.study_seed, index)
            try:
                self.plants.reset(i, _core.monte_carlo_run_seed(self.study_seed, index), js)
            except (ValueError, NotImplementedError):
                continue  # this draw's scenario does not validate: draw again
            self.samples[i] = list(samples)
            return self.observe(i)
        raise _core.ParameterError(
            "invalid parameter `dispersions`: 20 draws in a row gave invalid scenarios")

    def action_to_thrust(self, a: Any) -> np.ndarray:
        a = np.asarray(a, dtype=float).reshape(self.n, self.m)
        return self.u_mid + np.minimum(np.maximum(a, -1.0), 1.0) * self.u_half

    def step(self, a: Any) -> tuple:
        """(obs, reward, terminated, truncated, t, z1) for every plant: one call into the core
        maps the actions to thrust, steps every plant and computes the observations."""
        a = np.ascontiguousarray(a, dtype=float).reshape(self.n, self.m)
        obs, t, ok = self.plants._v.step_obs(a, self._mid, self._half, self._scale)
        nd = self.n_dof
        e = obs[:, :nd]
        z1 = obs[:, nd:2 * nd]
        r = np.asarray(self.reward(z1, e, obs[:, 3 * nd:], self.region), dtype=float)
        term = ~ok | (np.abs(e) > self.max_error).any(axis=-1)
        if term.any():
            r = np.where(term, r - self.terminal_penalty, r)
        trunc = ~term & (t >= self.t_end - 1e-9)
        return obs, r, term, trunc, t, z1

    def reason(self, i: int, obs: np.ndarray, t: float, term: bool, trunc: bool
               ) -> Optional[str]:
        """Why plant i's episode ended (None while it goes on): the plant's divergence
        message, the DOF whose |e| passed max_error, or the truncation time."""
        if term:
            status = self.plants.status(i)
            if status["status"] != "finished":
                return str(status.get("message") or status["status"])
            e = np.asarray(obs[:self.n_dof], dtype=float)
            names = (("x", "y", "z", "roll", "pitch", "yaw") if self.n_dof == 6 else ("yaw",))
            j = int(np.argmax(np.abs(e) / self.max_error))
            return (f"terminated at t = {t:.2f} s: |e| of {names[j]} = {abs(e[j]):.4g} > "
                    f"max_error {self.max_error[j]:.4g}")
        if trunc:
            return f"truncated at t = {t:.2f} s: episode_seconds = {self.t_end:g} s reached"
        return None


class AuvEnv(gym.Env):
    """One vehicle of `scenario` (a Scenario, paper scenario name, file or dict) as a
    Gymnasium environment; see the module docstring for spaces, reward and termination.

    dispersions: randomize each episode's scenario (``auvftc.montecarlo`` objects);
    study_seed: the seed of those Monte Carlo draws; reward: ``RegionReward`` or a callable
    ``(z1, e, u_norm, region) -> rewards``; episode_seconds: truncation time (default the
    scenario's t_final); max_error: |e| bounds per DOF that terminate an episode.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Any = "ellipse-case2", dispersions: Any = None,
                 reward: Optional[Callable] = None, episode_seconds: Optional[float] = None,
                 max_error: Optional[Sequence[float]] = None, terminal_penalty: float = 100.0,
                 study_seed: int = 0):
        super().__init__()
        self._e = _Engine(scenario, 1, dispersions, reward, episode_seconds, max_error,
                          terminal_penalty, study_seed)
        self.scenario = self._e.base
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._e.m,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self._e.obs_dim,),
                                            dtype=np.float32)
        self.dt = self._e.plants.dt

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        obs = self._e.reset_one(0, self.np_random)
        return obs, {"t": 0.0, "samples": list(self._e.samples[0])}

    def step(self, action: Any):
        obs, r, term, trunc, t, z1 = self._e.step(action)
        info = {"t": float(t[0]),
                "in_region": bool(np.all(np.abs(z1[0]) <= self._e.region)),
                "status": self._e.plants.status(0)["status"]}
        reason = self._e.reason(0, obs[0], float(t[0]), bool(term[0]), bool(trunc[0]))
        if reason is not None:
            info["reason"] = reason  # why the episode ended
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), info

    def thrust(self, action: Any) -> np.ndarray:
        """The thrust commands (N) an action stands for."""
        return self._e.action_to_thrust(action)[0]

    def action_for(self, u: Any) -> np.ndarray:
        """The action that stands for thrust commands `u` (N), clipped to [-1, 1]."""
        a = (np.asarray(u, dtype=float) - self._e.u_mid) / self._e.u_half
        return np.clip(a, -1, 1).astype(np.float32)


class AuvVecEnv(VectorEnv):
    """`num_envs` vehicles of one scenario (each episode randomized as in :class:`AuvEnv`),
    stepped together in one call into the core. Autoreset: next step (Gymnasium's default):
    after an environment ends, its next ``step`` resets it and returns its first observation
    with reward 0."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, scenario: Any = "ellipse-case2", dispersions: Any = None,
                 reward: Optional[Callable] = None, episode_seconds: Optional[float] = None,
                 max_error: Optional[Sequence[float]] = None, terminal_penalty: float = 100.0,
                 study_seed: int = 0):
        if int(num_envs) < 1:
            raise _core.ParameterError(
                f"invalid parameter `num_envs` = {num_envs}: expected an integer >= 1")
        self.num_envs = int(num_envs)
        self._e = _Engine(scenario, self.num_envs, dispersions, reward, episode_seconds,
                          max_error, terminal_penalty, study_seed)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(self._e.m,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(self._e.obs_dim,),
                                                   dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.num_envs, self._e.m),
                                       dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf,
                                            shape=(self.num_envs, self._e.obs_dim),
                                            dtype=np.float32)
        self._rngs = [np.random.default_rng(i) for i in range(self.num_envs)]
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: Any = None, options: Optional[Dict[str, Any]] = None):
        if seed is not None:
            seeds = ([int(seed) + i for i in range(self.num_envs)] if np.isscalar(seed)
                     else [int(s) for s in seed])
            from gymnasium.utils import seeding

            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        obs = np.stack([self._e.reset_one(i, self._rngs[i]) for i in range(self.num_envs)])
        self._needs_reset[:] = False
        return obs, {}

    def step(self, actions: Any):
        obs, r, term, trunc, t, _ = self._e.step(actions)
        ended = np.flatnonzero((term | trunc) & ~self._needs_reset)
        infos: Dict[str, Any] = {}
        if len(ended):
            # Gymnasium's vector convention: an array per key, and "_key" saying where it is set
            reasons = np.full(self.num_envs, None, dtype=object)
            for i in ended:
                reasons[i] = self._e.reason(int(i), obs[i], float(t[i]), bool(term[i]),
                                            bool(trunc[i]))
            infos = {"reason": reasons, "_reason": reasons != None}  # noqa: E711
        for i in np.flatnonzero(self._needs_reset):
            obs[i] = self._e.reset_one(i, self._rngs[i])
            r[i], term[i], trunc[i] = 0.0, False, False
        self._needs_reset = term | trunc
        return obs, r, term, trunc, infos


def register() -> None:
    """Register ``auvftc/Auv-v0`` with Gymnasium (``gymnasium.make("auvftc/Auv-v0",
    scenario=...)``)."""
    if "auvftc/Auv-v0" not in gym.registry:
        gym.register(id="auvftc/Auv-v0", entry_point="auvftc.gym_env:AuvEnv")


__all__ = ["AuvEnv", "AuvVecEnv", "RegionReward", "register"]
