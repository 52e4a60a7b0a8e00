"""``Scara-Track-v0``: a MuJoCo SCARA tracking an operational-space path (the report's 21 points by default).

One ``step``: check and clip the action → simulate ``control_dt`` (1 ms physics steps, with an optional inner
controller at every step) → observe → reward → return. Spaces, reward, termination and every kwarg are tabulated
in ``docs/env.md`` (generated from :data:`OBSERVATION_PARTS`, :data:`INFO_KEYS` and the constructor's signature).

Actions are joint torques/forces scaled by the effort limits: τ = a · τ_max, a ∈ [−1, 1]⁴. With an
``inner_controller`` the action is a *residual* added to the controller's torque: τ = u(t, q, q̇) + a · ρ · τ_max
with ρ = ``residual_scale``; the sum is clipped to ±τ_max.

Without measurement noise or rendering, ``step`` runs compiled (:mod:`scara_gym.step_kernel`; an inner controller
is called from C): the same computation as the Python step below, bit for bit, in a third to a half of the time.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from scara_gym import mjcf, step_kernel
from scara_gym.kinematics import forward_list
from scara_gym.params import ScaraParams
from scara_gym.task import InnerController, Task
from scara_gym.trajectory import Trajectory, load_path, random_path, report_trajectory
from scara_gym.validation import positive

PHYSICS_DT = mjcf.TIMESTEP

#: Named parts of the observation, in order: (name, size, meaning). All float32.
OBSERVATION_PARTS: tuple[tuple[str, int, str], ...] = (
    ("q", 4, "measured joint positions (θ1, θ2, d3, θ4) [rad, rad, m, rad]"),
    ("qd", 4, "measured joint velocities"),
    ("x", 4, "tool pose k(q) = (x, y, z, φ) from the measured q [m, m, m, rad]"),
    ("x_ref", 4, "reference x_d(t)"),
    ("xd_ref", 4, "reference velocity ẋ_d(t)"),
    ("xdd_ref", 4, "reference acceleration ẍ_d(t)"),
    ("q_ref", 4, "joint-space reference q_d(t) (closed-form IK)"),
    ("qd_ref", 4, "joint-space reference velocity q̇_d(t)"),
    ("qdd_ref", 4, "joint-space reference acceleration q̈_d(t)"),
    ("phase", 1, "progress along the path, t / path duration, clipped to [0, 1]"),
    ("error", 4, "tracking error x_d − x (from the measured q), φ component wrapped to [−π, π)"),
)

#: Layout of ``info["reference"]`` (25,): the reference part of the observation, (name, start, stop).
REFERENCE_PARTS: tuple[tuple[str, int, int], ...] = (
    ("x_ref", 0, 4), ("xd_ref", 4, 8), ("xdd_ref", 8, 12), ("q_ref", 12, 16), ("qd_ref", 16, 20),
    ("qdd_ref", 20, 24), ("phase", 24, 25),
)

#: What ``info`` holds after every reset and step (all copies: floats, bools, ints, str or fresh arrays).
INFO_KEYS: tuple[tuple[str, str], ...] = (
    ("t", "time of the returned state [s]"),
    ("q", "measured joint positions (4,) — what a controller may use; = q_true without measurement noise"),
    ("qd", "measured joint velocities (4,)"),
    ("q_true", "true joint positions (4,)"),
    ("qd_true", "true joint velocities (4,)"),
    ("x", "true tool pose (x, y, z, φ) (4,)"),
    ("x_ref", "reference x_d (4,)"),
    ("reference", "x_d, ẋ_d, ẍ_d, q_d, q̇_d, q̈_d, phase (25,), laid out as REFERENCE_PARTS"),
    ("error", "true tracking error x_d − x, φ wrapped to [−π, π) (4,)"),
    ("position_error", "‖x_d − x‖ over (x, y, z) [m]"),
    ("orientation_error", "|φ_d − φ| wrapped [rad]"),
    ("tau", "torques/forces applied during the last physics step (4,) [N m, N m, N, N m]"),
    ("reward_position", "weighted position tracking term"),
    ("reward_orientation", "weighted orientation tracking term"),
    ("reward_effort", "weighted effort term; the three terms sum to the reward exactly"),
    ("clipped", "action components clipped to [−1, 1] in this step"),
    ("clip_count", "action components clipped since reset"),
    ("saturated", "physics steps in this step at which a joint torque hit its effort limit"),
    ("payload_mass", "simulated payload of this episode [kg]"),
    ("friction_scale", "factor on F_v in this episode"),
    ("diverged", "True when the simulation became non-finite (the episode is terminated)"),
    ("termination", "why the episode terminated: '', 'position_error', 'orientation_error', 'velocity', "
                    "'diverged'"),
)

#: Every constructor kwarg with its meaning (docs/env.md's table is generated from this and the signature).
KWARG_DOCS: Mapping[str, str] = {
    "trajectory": "None/'report' (the report's 21-point path), 'random' (a new `random_path` from the env's RNG at "
                  "every reset), a `Trajectory`, or a TOML path file",
    "payload_mass": "simulated tip payload [kg] (the report's 3 kg)",
    "params": "the robot (`ScaraParams`); the MJCF is generated from it",
    "control_dt": "control period [s]; a whole multiple of the 1 ms physics step",
    "hold_time": "time the end point is held after the path [s]; truncation at path duration + hold_time",
    "window": "if set, episodes are windows of this length [s] starting at a random time on the reference",
    "payload_known": "if True the nominal model given to controllers (`env.task.params`) includes the payload",
    "payload_range": "(low, high) [kg]: payload drawn uniformly per episode (overrides payload_mass)",
    "friction_range": "(low, high): factor on F_v drawn uniformly per episode",
    "init_noise": "std of the Gaussian noise on the initial joint positions [rad, m]",
    "position_noise": "std of the measurement noise on q in the observation and info['q'] [rad, m]",
    "velocity_noise": "std of the measurement noise on q̇ [rad/s, m/s]",
    "reward_weights": "weights of the reward terms {'position', 'orientation', 'effort'}",
    "position_scale": "σ_p of the position term w_p·exp(−‖e_p‖/σ_p) [m]",
    "orientation_scale": "σ_φ of the orientation term w_φ·exp(−|e_φ|/σ_φ) [rad]",
    "max_position_error": "termination bound on ‖e_p‖ [m]",
    "max_orientation_error": "termination bound on |e_φ| [rad]",
    "inner_controller": "an `InnerController` run at every physics step; the action becomes a residual",
    "residual_scale": "ρ (one number or one per joint): with an inner controller, τ = u + a·ρ·τ_max",
    "render_mode": "None, 'rgb_array' (headless with MUJOCO_GL=egl) or 'human' (MuJoCo viewer)",
    "width": "rendered image width [px]",
    "height": "rendered image height [px]",
    "camera": "camera of the scene: 'overview' or 'top'",
}

DEFAULT_REWARD_WEIGHTS: Mapping[str, float] = {"position": 1.0, "orientation": 0.3, "effort": 0.05}

_TWO_PI = 2.0 * math.pi
_PACK45 = struct.Struct("45d").pack
_PACK61 = struct.Struct("61d").pack


def _wrap(angle: float) -> float:
    """angle wrapped to [−π, π) (scara_gym/_step.c computes the same, bit for bit)."""
    return (angle + math.pi) % _TWO_PI - math.pi


class ScaraTrackEnv(gym.Env):
    """Track a path with the MuJoCo SCARA. See the module docstring and ``docs/env.md``."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        trajectory: Trajectory | str | Path | None = None,
        payload_mass: float = 3.0,
        params: ScaraParams | None = None,
        control_dt: float = 0.001,
        hold_time: float = 5.0,
        window: float | None = None,
        payload_known: bool = False,
        payload_range: tuple[float, float] | None = None,
        friction_range: tuple[float, float] | None = None,
        init_noise: float = 0.0,
        position_noise: float = 0.0,
        velocity_noise: float = 0.0,
        reward_weights: Mapping[str, float] | None = None,
        position_scale: float = 0.005,
        orientation_scale: float = 0.05,
        max_position_error: float = 0.1,
        max_orientation_error: float = 1.0,
        inner_controller: InnerController | None = None,
        residual_scale: float | tuple[float, float, float, float] = 0.1,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
    ) -> None:
        self.params = params if params is not None else ScaraParams()
        if not isinstance(self.params, ScaraParams):
            raise ValueError(f"params must be a ScaraParams, got {type(params).__name__}")
        self.payload_mass = positive(payload_mass, "payload_mass", allow_zero=True)
        self.control_dt = positive(control_dt, "control_dt")
        ratio = self.control_dt / PHYSICS_DT
        self._substeps = int(round(ratio))
        if self._substeps < 1 or abs(ratio - self._substeps) > 1e-9:
            raise ValueError(f"control_dt must be a whole multiple of the physics step {PHYSICS_DT} s, "
                             f"got {control_dt}")
        self.hold_time = positive(hold_time, "hold_time", allow_zero=True)
        self.window = None if window is None else positive(window, "window")
        self.payload_known = bool(payload_known)
        self.payload_range = _range(payload_range, "payload_range", allow_zero=True)
        self.friction_range = _range(friction_range, "friction_range")
        self.init_noise = positive(init_noise, "init_noise", allow_zero=True)
        self.position_noise = positive(position_noise, "position_noise", allow_zero=True)
        self.velocity_noise = positive(velocity_noise, "velocity_noise", allow_zero=True)
        self._noisy = self.position_noise > 0 or self.velocity_noise > 0
        weights = dict(DEFAULT_REWARD_WEIGHTS)
        for key, value in (reward_weights or {}).items():
            if key not in weights:
                raise ValueError(f"reward_weights: unknown term {key!r}; the terms are {sorted(weights)}")
            weights[key] = positive(value, f"reward_weights[{key!r}]", allow_zero=True)
        self.reward_weights = weights
        self._w_pos, self._w_ori, self._w_eff = weights["position"], weights["orientation"], weights["effort"]
        self.position_scale = positive(position_scale, "position_scale")
        self.orientation_scale = positive(orientation_scale, "orientation_scale")
        self.max_position_error = positive(max_position_error, "max_position_error")
        self.max_orientation_error = positive(max_orientation_error, "max_orientation_error")
        if inner_controller is not None and not isinstance(inner_controller, InnerController):
            raise ValueError("inner_controller must have reset(task) and __call__(t, q, qd) -> tau")
        self.inner_controller = inner_controller
        if np.ndim(residual_scale) == 0:
            self.residual_scale = positive(residual_scale, "residual_scale")
            self._residual = tuple(self.residual_scale * e for e in self.params.effort_limits)
        else:
            scales = tuple(positive(v, "residual_scale") for v in residual_scale)
            if len(scales) != 4:
                raise ValueError(f"residual_scale must be one number or four, got {residual_scale!r}")
            self.residual_scale = scales
            self._residual = tuple(s * e for s, e in zip(scales, self.params.effort_limits, strict=True))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.width, self.height = int(positive(width, "width")), int(positive(height, "height"))
        self.camera = camera

        self._random_paths = isinstance(trajectory, str) and trajectory == "random"
        if self._random_paths:
            self._fixed_trajectory = None
        elif trajectory is None or (isinstance(trajectory, str) and trajectory == "report"):
            self._fixed_trajectory = report_trajectory(self.params)
        elif isinstance(trajectory, Trajectory):
            trajectory.check_reachable(self.params)
            self._fixed_trajectory = trajectory
        elif isinstance(trajectory, str | Path):
            self._fixed_trajectory = load_path(trajectory, params=self.params)
        else:
            raise ValueError("trajectory must be None, 'report', 'random', a Trajectory or a TOML path file, "
                             f"got {type(trajectory).__name__}")

        self.model = mjcf.load_model(self.params)
        self.data = mujoco.MjData(self.model)
        if camera not in [self.model.camera(i).name for i in range(self.model.ncam)]:
            raise ValueError(f"camera must be one of the model's cameras, got {camera!r}")
        self._viscous = self.params.viscous.copy()
        self._model_payload, self._model_friction = self.params.payload_mass, 1.0  # what self.model holds now
        self._effort = self.params.effort_limits
        # the constants of the observation and reward, in one tuple (the compiled step gets the same one)
        self._hot = (self.params.a1, self.params.a2, self.params.d0, self._w_pos, 1.0 / self.position_scale,
                     self._w_ori, 1.0 / self.orientation_scale, self.max_position_error, self.max_orientation_error,
                     *self.params.velocity_limits)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_structure = {name: size for name, size, _ in OBSERVATION_PARTS}
        self.observation_space = self._make_observation_space()
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / max(self.control_dt, 0.02))))

        self._reference_cache: tuple[Any, ...] | None = None
        self._make_kernel()
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self._trace: list[list[float]] | None = None
        self._path_cache: tuple = (None, None)  # (trajectory, its polyline for rendering)
        self.task: Task | None = None
        self._k = 0
        self._n_steps = 0
        self._t0 = 0.0

    @property
    def compiled_step(self) -> bool:
        """True when ``step`` runs compiled (:mod:`scara_gym.step_kernel`), False for the Python step."""
        return self._kernel is not None

    def _make_kernel(self) -> None:
        """The compiled step (scara_gym/step_kernel.py) where it applies; None runs the Python step below."""
        self._kernel = step_kernel.make(self, _action)
        # what the kernel holds (it steps these objects): rebuilt at reset if one of them was replaced
        self._kernel_for = (self.inner_controller, self.model, self.data)

    # ---- spaces ----
    def _make_observation_space(self) -> spaces.Box:
        p = self.params
        reach = p.a1 + p.a2
        phi_max = abs(p.joint_lower[0]) + abs(p.joint_lower[1]) + abs(p.joint_lower[3]) + 1.0
        qlo, qhi = np.array(p.joint_lower) - 0.5, np.array(p.joint_upper) + 0.5
        vel = np.array(p.velocity_limits) * 1.5
        xlo = np.array([-reach - 0.1, -reach - 0.1, p.d0 - p.joint_upper[2] - 0.6, -phi_max])
        xhi = np.array([reach + 0.1, reach + 0.1, p.d0 - p.joint_lower[2] + 0.6, phi_max])
        big_v, big_a = np.full(4, 50.0), np.full(4, 1e4)
        elo = np.array([-3 * reach, -3 * reach, -3.0, -math.pi])
        bounds = {"q": (qlo, qhi), "qd": (-vel, vel), "x": (xlo, xhi), "x_ref": (xlo, xhi),
                  "xd_ref": (-big_v, big_v), "xdd_ref": (-big_a, big_a), "q_ref": (qlo, qhi),
                  "qd_ref": (-big_v, big_v), "qdd_ref": (-big_a, big_a), "error": (elo, -elo),
                  "phase": (np.zeros(1), np.ones(1))}
        lo = np.concatenate([bounds[n][0] for n, _, _ in OBSERVATION_PARTS]).astype(np.float32)
        hi = np.concatenate([bounds[n][1] for n, _, _ in OBSERVATION_PARTS]).astype(np.float32)
        self._obs_low, self._obs_high = lo, hi
        return spaces.Box(lo, hi, dtype=np.float32)

    def observation_parts(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Split an observation into its named parts (copies)."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.observation_space.shape[0]:
            raise ValueError(f"obs must have {self.observation_space.shape[0]} entries, got shape {obs.shape}")
        out, i = {}, 0
        for name, size, _ in OBSERVATION_PARTS:
            out[name] = obs[..., i:i + size].copy()
            i += size
        return out

    # ---- episode set-up ----
    def _reference(self, traj: Trajectory, t0: float, n: int) -> tuple[list[list[float]] | None, np.ndarray]:
        """Rows [x_d, ẋ_d, ẍ_d, q_d, q̇_d, q̈_d, phase] (25 floats) at t0 + k·control_dt, k = 0..n: one read-only
        (n + 1, 25) array for the compiled step, and as lists of floats for the Python step (None when the compiled
        step runs: a 45 s path at 1 ms is 1.1 M floats)."""
        key = (id(traj), t0, n, self.control_dt)
        cache = self._reference_cache
        if cache is not None and cache[0] == key:
            if cache[1] is None and self._kernel is None:
                self._reference_cache = cache = (key, cache[2].tolist(), *cache[2:])
            return cache[1], cache[2]
        t = t0 + self.control_dt * np.arange(n + 1)
        x, xd, xdd = traj.sample(t)
        q, qd, qdd = traj.sample_joint(t, self.params)
        phase = np.clip(t / traj.duration, 0.0, 1.0)[:, None]
        table = np.hstack([x, xd, xdd, q, qd, qdd, phase])
        lo, hi = self._obs_low[12:37], self._obs_high[12:37]
        bad = (table < lo) | (table > hi)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise ValueError(f"trajectory: the reference at t = {t[k]:.3f} s leaves the observation bounds "
                             f"(entry {j}: {table[k, j]:.4g}); the path is too fast for this env")
        table = np.ascontiguousarray(table, dtype=np.float64)
        table.flags.writeable = False
        rows = table.tolist() if self._kernel is None else None
        self._reference_cache = (key, rows, table, traj)  # holds traj so its id is not reused while cached
        return rows, table

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        rng = self.np_random
        traj = options.pop("trajectory", None)
        if traj is None:
            traj = random_path(rng, params=self.params) if self._random_paths else self._fixed_trajectory
        elif not isinstance(traj, Trajectory):
            raise ValueError(f"options['trajectory'] must be a Trajectory, got {type(traj).__name__}")
        payload = options.pop("payload_mass", None)
        if payload is None:
            payload = rng.uniform(*self.payload_range) if self.payload_range else self.payload_mass
        payload = positive(payload, "payload_mass", allow_zero=True)
        friction = rng.uniform(*self.friction_range) if self.friction_range else 1.0
        total = traj.duration + self.hold_time
        if self.window is not None:
            span = max(0.0, total - self.window)
            steps_span = int(span / self.control_dt)
            start_k = int(rng.integers(0, steps_span + 1)) if steps_span > 0 else 0
            t0 = start_k * self.control_dt
            n_steps = int(round(min(self.window, total - t0) / self.control_dt))
        else:
            t0 = 0.0
            n_steps = int(round(total / self.control_dt))
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; known: trajectory, payload_mass")
        self._ref, self._ref_table = self._reference(traj, t0, n_steps)
        self._traj, self._t0, self._n_steps, self._k = traj, t0, n_steps, 0
        self._payload, self._friction = float(payload), float(friction)

        simulated = self.params.with_payload(payload)
        if payload != self._model_payload:
            mjcf.set_payload(self.model, simulated, self.data)
            self._model_payload = payload
        if friction != self._model_friction:
            self.model.dof_damping[:] = self._viscous * friction
            self._model_friction = friction
        mujoco.mj_resetData(self.model, self.data)
        row = self._ref_table[0]
        q = row[12:16].copy()
        if self.init_noise > 0:
            q = q + rng.normal(0.0, self.init_noise, 4)
        self.data.qpos[:] = np.clip(q, self.params.lower, self.params.upper)
        self.data.qvel[:] = row[16:20]
        self.data.time = t0
        mujoco.mj_forward(self.model, self.data)
        self._warning = self.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._bad_qacc = int(self._warning.number)
        self._clip_count = 0
        self._tau = [0.0, 0.0, 0.0, 0.0]
        nominal = simulated if self.payload_known else self.params.with_payload(0.0)
        self.task = Task(trajectory=traj, params=nominal, dt=self.control_dt, physics_dt=PHYSICS_DT,
                         duration=total, start_time=t0)
        if self.inner_controller is not None:
            self.inner_controller.reset(Task(trajectory=traj, params=nominal, dt=PHYSICS_DT, physics_dt=PHYSICS_DT,
                                             duration=total, start_time=t0))
        self._trace = [] if self.render_mode is not None else None
        self._trace_every = max(1, int(round(0.02 / self.control_dt)))
        if self._kernel is not None:
            held = self._kernel_for
            if held[0] is not self.inner_controller or held[1] is not self.model or held[2] is not self.data:
                self._make_kernel()
            obs, info = self._kernel.reset(self._ref_table, t0, n_steps, self._payload, self._friction)
        else:
            obs, info, _ = self._observe(0, 0, 0.0, False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    # ---- the step ----
    def step(self, action):
        if self._kernel is not None:
            return self._kernel.step(action)
        if self._k >= self._n_steps:
            if self.task is None:
                raise RuntimeError("call reset() before step()")
            raise RuntimeError("the episode is over (truncated/terminated): call reset()")
        a = _action(action)
        a0, a1, a2, a3 = a
        clipped = (a0 > 1.0 or a0 < -1.0) + (a1 > 1.0 or a1 < -1.0) + (a2 > 1.0 or a2 < -1.0) + \
            (a3 > 1.0 or a3 < -1.0)
        if clipped:
            a0, a1, a2, a3 = (min(1.0, max(-1.0, v)) for v in a)
            self._clip_count += clipped
        e0, e1, e2, e3 = self._effort
        model, data = self.model, self.data
        inner = self.inner_controller
        if inner is None:
            tau = [a0 * e0, a1 * e1, a2 * e2, a3 * e3]
            ctrl = data.ctrl
            ctrl[0], ctrl[1], ctrl[2], ctrl[3] = tau
            if self._substeps == 1:
                mujoco.mj_step(model, data)
            else:
                mujoco.mj_step(model, data, self._substeps)
            saturated = self._substeps if (clipped or 1.0 in (a0, a1, a2, a3, -a0, -a1, -a2, -a3)) else 0
        else:
            tau, saturated = self._step_inner((a0, a1, a2, a3))
        self._tau = tau
        self._k += 1
        effort_term = -self._w_eff * 0.25 * (a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3)
        diverged = self._warning.number != self._bad_qacc
        obs, info, terminated = self._observe(clipped, saturated, effort_term, diverged)
        truncated = not terminated and self._k >= self._n_steps
        if terminated:
            self._n_steps = self._k  # no step after a termination
        if self.render_mode == "human":
            self.render()
        return obs, info["reward_position"] + info["reward_orientation"] + effort_term, terminated, truncated, info

    def _step_inner(self, a: tuple[float, float, float, float]) -> tuple[list[float], int]:
        """Run the inner controller plus the residual at every physics step; returns (last τ, saturated steps)."""
        model, data, eff, rs = self.model, self.data, self._effort, self._residual
        res = [a[i] * rs[i] for i in range(4)]
        base = self._t0 + self._k * self.control_dt
        inner = self.inner_controller
        ctrl = data.ctrl
        saturated = 0
        for sub in range(self._substeps):
            u = inner(base + sub * PHYSICS_DT, data.qpos.copy(), data.qvel.copy())
            tau = [float(u[i]) + res[i] for i in range(4)]
            hit = False
            for i in range(4):
                if tau[i] > eff[i]:
                    tau[i], hit = eff[i], True
                elif tau[i] < -eff[i]:
                    tau[i], hit = -eff[i], True
            saturated += hit
            ctrl[0], ctrl[1], ctrl[2], ctrl[3] = tau
            mujoco.mj_step(model, data)
        return tau, saturated

    def _observe(self, clipped: int, saturated: int, effort_term: float, diverged: bool):
        """Build (obs, info, terminated) for the current state."""
        data = self.data
        _, _, _, w_pos, inv_sp, w_ori, inv_so, max_pos, max_ori, v0, v1, v2, v3 = self._hot
        q_true = data.qpos.tolist()
        qd_true = data.qvel.tolist()
        row = self._ref[self._k]
        if not math.isfinite(q_true[0] + q_true[1] + q_true[2] + q_true[3] + qd_true[0] + qd_true[1] + qd_true[2]
                         + qd_true[3]):
            diverged = True
        if diverged:  # MuJoCo resets a diverging state itself; never report non-finite numbers
            q_true = [v if math.isfinite(v) else 0.0 for v in q_true]
            qd_true = [v if math.isfinite(v) else 0.0 for v in qd_true]
        x = forward_list(q_true, self.params)
        ex, ey, ez = row[0] - x[0], row[1] - x[1], row[2] - x[2]
        ephi = _wrap(row[3] - x[3])
        pos_err = math.sqrt(ex * ex + ey * ey + ez * ez)
        ori_err = abs(ephi)
        r_pos = w_pos * math.exp(-pos_err * inv_sp)
        r_ori = w_ori * math.exp(-ori_err * inv_so)

        termination = ""
        if diverged:
            termination = "diverged"
        elif pos_err > max_pos:
            termination = "position_error"
        elif ori_err > max_ori:
            termination = "orientation_error"
        else:
            if abs(qd_true[0]) > v0 or abs(qd_true[1]) > v1 or abs(qd_true[2]) > v2 or abs(qd_true[3]) > v3:
                termination = "velocity"
        terminated = termination != ""

        # one fresh read-only buffer per call: obs (41) = q, qd, x, reference (25), error | x_true, error_true, tau
        # (+ q_true, qd_true with measurement noise); every array in info is a view of it (struct.pack is the
        # cheapest way from Python floats to an array here)
        if self._noisy:
            n = self.np_random.normal(0.0, 1.0, 8).tolist()
            sq, sv = self.position_noise, self.velocity_noise
            q = [q_true[i] + sq * n[i] for i in range(4)]
            qd = [qd_true[i] + sv * n[4 + i] for i in range(4)]
            xm = forward_list(q, self.params)
            err_m = [row[0] - xm[0], row[1] - xm[1], row[2] - xm[2], _wrap(row[3] - xm[3])]
            buf = np.frombuffer(_PACK61(*q, *qd, *xm, *row, *err_m, *x, ex, ey, ez, ephi, *self._tau, *q_true,
                                        *qd_true))
            qt, qdt, xt, et, tau = buf[53:57], buf[57:61], buf[41:45], buf[45:49], buf[49:53]
            qm, qdm = buf[0:4], buf[4:8]
        else:
            buf = np.frombuffer(_PACK45(*q_true, *qd_true, *x, *row, ex, ey, ez, ephi, *self._tau))
            qt = qm = buf[0:4]
            qdt = qdm = buf[4:8]
            xt, et, tau = buf[8:12], buf[37:41], buf[41:45]
        obs = buf[:41].astype(np.float32)
        if terminated:
            np.clip(obs, self._obs_low, self._obs_high, out=obs)
        info = {
            "t": self._t0 + self._k * self.control_dt, "q": qm, "qd": qdm, "q_true": qt, "qd_true": qdt, "x": xt,
            "x_ref": buf[12:16], "reference": buf[12:37], "error": et, "position_error": pos_err,
            "orientation_error": ori_err, "tau": tau, "reward_position": r_pos, "reward_orientation": r_ori,
            "reward_effort": effort_term, "clipped": clipped, "clip_count": self._clip_count,
            "saturated": saturated, "payload_mass": self._payload, "friction_scale": self._friction,
            "diverged": diverged, "termination": termination,
        }
        if self._trace is not None and self._k % self._trace_every == 0:
            self._trace.append(x[:3])
        return obs, info, terminated

    # ---- rendering ----
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        if self.render_mode == "human":
            return self._render_human()
        return self._render_rgb()

    def _render_rgb(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width, max_geom=4000)
        self._renderer.update_scene(self.data, camera=self.camera)
        if self.task is not None:
            from scara_gym.rendering import add_path

            add_path(self._renderer.scene, self._path_points(), rgba=(0.1, 0.6, 0.2, 1.0))
            if self._trace is not None and len(self._trace) > 1:
                add_path(self._renderer.scene, np.array(self._trace), rgba=(0.85, 0.1, 0.1, 1.0), width=3.0)
        return self._renderer.render().copy()

    def _path_points(self) -> np.ndarray:
        traj = self._traj
        if self._path_cache[0] is not traj:
            self._path_cache = (traj, traj.sample(np.linspace(0.0, traj.duration, 400))[0][:, :3])
        return self._path_cache[1]

    def _render_human(self):
        if self._viewer is None:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not travel; rebuilt lazily
        state["_viewer"] = None
        state.pop("_warning", None)  # a view into data.warning: re-taken from the unpickled data
        kernel = state.pop("_kernel", None)  # holds addresses into this process's MjData: rebuilt
        state["_kernel_state"] = kernel.get_state() if kernel is not None else None
        return state

    def __setstate__(self, state):
        kernel_state = state.pop("_kernel_state", None)
        self.__dict__.update(state)
        if "_bad_qacc" in state:
            self._warning = self.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._make_kernel()
        if self.task is None:
            return
        if kernel_state is None:  # pickled from the Python step
            kernel_state = (self._k, self._n_steps, self._clip_count, self._bad_qacc, *self._tau, 1)
        if self._kernel is not None:
            self._kernel.reset(self._ref_table, self._t0, len(self._ref_table) - 1, self._payload, self._friction)
            self._kernel.set_state(kernel_state)
        else:  # pickled from the compiled step, unpickled where only the Python step runs
            self._k, self._n_steps, self._clip_count, self._bad_qacc = kernel_state[:4]
            self._tau = list(kernel_state[4:8])
            if self._ref is None:
                self._ref = self._ref_table.tolist()


def _action(action) -> list[float]:
    """The action as 4 Python floats; ``ValueError`` for a wrong shape or a non-finite entry."""
    if type(action) is np.ndarray and action.shape == (4,):
        a = action.tolist()
        if math.isfinite(a[0] + a[1] + a[2] + a[3]):  # a NaN or an inf anywhere makes the sum non-finite
            return a
    else:
        try:
            arr = np.asarray(action, dtype=np.float64) if not isinstance(action, str) else None
        except (TypeError, ValueError):
            raise ValueError(f"action must be 4 numbers, got {action!r}") from None
        if arr is None or arr.shape != (4,):
            shape = None if arr is None else arr.shape
            raise ValueError(f"action must have shape (4,), got {shape}")
        a = arr.tolist()
    for v in a:
        if not math.isfinite(v):
            raise ValueError(f"action must be finite, got {a}")
    return a


def _range(value, name: str, allow_zero: bool = False) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be None or a pair (low, high), got {value!r}") from None
    positive(lo, f"{name}[0]", allow_zero=allow_zero)
    positive(hi, f"{name}[1]", allow_zero=allow_zero)
    if lo > hi:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo, hi
