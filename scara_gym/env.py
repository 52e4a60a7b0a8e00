"""``Scara-Track-v0``: a MuJoCo SCARA tracking an operational-space path (the report's 21 points by default).

One ``step``: check and clip the action → simulate ``control_dt`` (1 ms physics steps, with an optional inner
controller at every step) → observe, reward, terminate (:mod:`scara_gym.tracking`) → return. Spaces, reward,
termination and every kwarg are tabulated in ``docs/env.md`` (generated from :data:`OBSERVATION_PARTS`,
:data:`INFO_KEYS` and the constructor's signature). Many arms in one process: :mod:`scara_gym.vector_env`
(``gym.make_vec("Scara-Track-v0", num_envs=N, vectorization_mode="vector_entry_point")``).

Actions are joint torques/forces scaled by the effort limits: τ = a · τ_max, a ∈ [−1, 1]⁴. With an
``inner_controller`` the action is a *residual* added to the controller's torque: τ = u(t, q, q̇) + a · ρ · τ_max
with ρ = ``residual_scale``; the sum is clipped to ±τ_max. With ``residual_headroom`` h the residual is first cut
to what keeps |τ| ≤ h·τ_max, the controller's own u never; where u alone is past it, the residual only pulls back
(:mod:`scara_gym.actuation`).

Disturbances unknown to the controllers (pick-and-place, actuator delay and noise, randomised link and drive
parameters, a force pulse on the tool), all off by default: :mod:`scara_gym.disturbances`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from scara_gym import actuation, disturbances, episode, mjcf, validation
from scara_gym import drive as drives
from scara_gym.actuation import clip_rows
from scara_gym.bounds import bounded
from scara_gym.compiled import jit
from scara_gym.drive import Drive, DriveRange
from scara_gym.native_step import mj_step
from scara_gym.params import ScaraParams
from scara_gym.plant import Plant
from scara_gym.task import InnerController, Task
from scara_gym.tracking import (
    INFO_KEYS,
    OBSERVATION_PARTS,
    OBSERVATION_SIZE,
    OBSERVATION_SLICES,
    RECORD_WIDTH,
    REFERENCE_PARTS,
    Tracking,
    info_of_one,
    observe,
    observe_rows,
)
from scara_gym.trajectory import Trajectory, load_path, report_trajectory
from scara_gym.validation import positive
from scara_gym.viewer import HumanViewer

MAX_IMAGE_SIZE = 4096  #: px, per side of a rendered image
#: frames per second [1/s] the env aims its rendering at: a frame every round(1 / (RENDER_FPS · control_dt)) steps
RENDER_FPS = 50
#: Largest std of the measurement noise on q [rad, m] and q̇ [rad/s, m/s]: 10 σ stays inside the observation box's
#: margin around the joint and velocity limits (0.5 rad or m; half the slowest velocity limit, 0.75 m/s)
MAX_MEASUREMENT_NOISE = 0.05
__all__ = ["INFO_KEYS", "KWARG_DOCS", "OBSERVATION_PARTS", "REFERENCE_PARTS", "ScaraTrackEnv"]

#: Every constructor kwarg with its meaning (docs/env.md's table is generated from this and the signature).
KWARG_DOCS: Mapping[str, str] = {
    "trajectory": "None/'report' (the report's 21-point path), 'random' (a new `random_path` from the env's RNG at "
                  "every reset), a `Trajectory`, or a TOML path file",
    "payload_mass": "simulated tip payload [kg]; None: `params.payload_mass` (the report's 3 kg). Give it here or "
                    "in `params`, not both with different values",
    "params": "the robot (`ScaraParams`); the MJCF is generated from it",
    "control_dt": "control period [s]; a whole multiple of the 1 ms physics step",
    "hold_time": "time the end point is held after the path [s]; truncation at path duration + hold_time",
    "window": "if set, episodes are windows of this length [s] starting at a random time on the reference",
    "payload_known": "if True the nominal model given to controllers (`env.task.params`) includes the payload",
    "payload_range": "(low, high) [kg]: payload drawn uniformly per episode (overrides payload_mass)",
    "friction_range": "(low, high): factor on F_v drawn uniformly per episode",
    "init_noise": "std of the Gaussian noise on the initial joint positions [rad, m]",
    "position_noise": f"std of the measurement noise on q in the observation and info['q'] [rad, m], at most "
                      f"{MAX_MEASUREMENT_NOISE:g}",
    "velocity_noise": f"std of the measurement noise on q̇ [rad/s, m/s], at most {MAX_MEASUREMENT_NOISE:g}",
    "reward_weights": "weights of the reward terms {'position', 'orientation', 'effort'}",
    "position_scale": "σ_p of the position term w_p·exp(−‖e_p‖/σ_p) [m]",
    "orientation_scale": "σ_φ of the orientation term w_φ·exp(−|e_φ|/σ_φ) [rad]",
    "max_position_error": "termination bound on ‖e_p‖ [m]",
    "max_orientation_error": "termination bound on |e_φ| [rad]",
    "inner_controller": "an `InnerController` run at every physics step; the action becomes a residual",
    "residual_scale": "ρ (one number or one per joint): with an inner controller, τ = u + a·ρ·τ_max",
    "residual_headroom": "h: with an inner controller, the residual is cut to what keeps u + a·ρ·τ_max within "
                         "±h·τ_max (u itself never; past it the residual only pulls back); None: the sum is clipped "
                         "to ±τ_max",
    "render_mode": "None, 'rgb_array' (headless with MUJOCO_GL=egl), 'rgb_array_list' (a frame every "
                   "`render_every` steps, returned as a list: for RecordVideo) or 'human' (MuJoCo's viewer in real "
                   "time; needs a display)",
    "width": "rendered image width [px]",
    "height": "rendered image height [px]",
    "camera": "camera of the scene: 'overview' or 'top'",
    "torque_delay": "transport delay [s] on the applied torque (inner controller + action), a whole multiple of "
                    f"1 ms, at most {disturbances.MAX_TORQUE_DELAY:g} s; the first d ms apply the first command",
    "torque_noise": "std of Gaussian noise on the applied torque, as a fraction of the effort limit, drawn per "
                    f"physics step and joint (at most {disturbances.MAX_TORQUE_NOISE:g}); clipped to ±τ_max",
    "param_randomization": "r: per episode, uniform factors in [1−r, 1+r] on each link's mass and inertia, each "
                           "rotor inertia (armature) and motor viscous friction (damping), unknown to the "
                           f"controllers; at most {disturbances.MAX_PARAM_RANDOMIZATION:g}",
    "force_pulse": "(t_start [s], duration [s], (fx, fy, fz) [N]): a world-frame force on the tool (wrist body, "
                   "xfrc_applied) during [t_start, t_start + duration) of path time; times whole ms, "
                   f"‖F‖ <= {disturbances.MAX_PULSE_FORCE:g} N",
    "pick_place": "(pick, place): 0-based indices of two stop points of the path; the payload is on the tool "
                  "only from the pick's knot time to the place's (mass 0 before and after). 'random': two "
                  "interior stop points drawn per episode",
    "drive": "the robot's drive trains: 'ideal' (None: the controllers' model, rigid and viscous), 'industrial', "
             "'worn', or a `scara_gym.drive.Drive` (friction, elastic joints 1-2, current lag, gain error, "
             "cogging, encoders, delays: docs/model.md#drives); unknown to the controllers, which are given the "
             "encoders' motor-side reading",
    "drive_range": "(low, high) drives (names or `Drive`s of one structure) or a `DriveRange`: each episode's "
                   "drive drawn between them, every number uniform; instead of `drive`",
}


class ScaraTrackEnv(gym.Env):
    """Track a path with the MuJoCo SCARA. See the module docstring and ``docs/env.md``."""

    metadata = {"render_modes": ["human", "rgb_array", "rgb_array_list"], "render_fps": RENDER_FPS}
    observation_space: spaces.Box

    def __init__(
        self,
        trajectory: Trajectory | str | Path | None = None,
        payload_mass: float | None = None,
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
        residual_headroom: float | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
        torque_delay: float = 0.0,
        torque_noise: float = 0.0,
        param_randomization: float = 0.0,
        force_pulse: tuple[float, float, tuple[float, float, float]] | None = None,
        pick_place: tuple[int, int] | str | None = None,
        drive: str | Drive | DriveRange | None = None,
        drive_range: tuple[str | Drive, str | Drive] | DriveRange | None = None,
    ) -> None:
        self.params = _robot(params, payload_mass)
        self.payload_mass = self.params.payload_mass
        self.control_dt = bounded(control_dt, "control_dt")
        self.substeps = substeps(self.control_dt)
        self._noise = (_noise_std(position_noise, "position_noise"), _noise_std(velocity_noise, "velocity_noise"))
        self._noisy = self._noise != (0.0, 0.0)  # (a plain bool: read at every step)
        self._measured = np.zeros((1, 8))  # the measured (q, q̇) of the last observation
        self._stds, self._failed = np.array(self._noise), np.zeros(1, dtype=np.int64)
        path = _trajectory(trajectory, self.params)
        self.disturbances = disturbances.check(torque_delay, torque_noise, param_randomization, force_pulse,
                                               pick_place, path)
        self.drive = _drive(drive, drive_range, self.params)
        _check_delays(self.disturbances, self.drive)
        self.settings = episode.check_settings(episode.Settings(
            params=self.params, trajectory=path,
            payload_mass=self.payload_mass, payload_range=_range(payload_range, "payload_range"),
            friction_range=_range(friction_range, "friction_range"),
            hold_time=bounded(hold_time, "hold_time"),
            window=None if window is None else bounded(window, "window"), control_dt=self.control_dt,
            init_noise=bounded(init_noise, "init_noise"),
            payload_known=_flag(payload_known, "payload_known"), disturbances=self.disturbances, drive=self.drive))
        self.tracking = Tracking.make(self.params, reward_weights, position_scale, orientation_scale,
                                      max_position_error, max_orientation_error)
        self.inner_controller = _inner(inner_controller)
        self.residual_scale, self.residual = _residual(residual_scale, self.params)
        self.residual_headroom, self.residual_bound = _headroom(residual_headroom, self.inner_controller,
                                                                self.params)
        self._effort = self.params.effort  # τ_max (4,), read at every step
        self.render_mode = _render_mode(render_mode, self.metadata["render_modes"])
        self.width, self.height = _image_size(width, "width"), _image_size(height, "height")
        self.plant = Plant(self.params, self.disturbances, 1, drive=self.drive)
        self._law = _law(self.inner_controller)
        self._clipped, self._counts = np.empty((2, 1, 4)), np.empty((1, 2), dtype=np.int64)
        self._bind_views()
        self._tau = np.zeros((1, 4))  # the torques applied in the last physics step
        self.camera = _camera(camera, self.model)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_structure = {name: size for name, size, _ in OBSERVATION_PARTS}
        self.obs_bounds = self.tracking.bounds
        self.observation_space = spaces.Box(*self.obs_bounds, dtype=np.float32)
        #: control steps between two frames: ``render_fps`` = 1 / (render_every · control_dt) plays in real time
        self.render_every = max(1, int(round(1.0 / (RENDER_FPS * self.control_dt))))
        self.metadata = dict(self.metadata, render_fps=_fps(self.render_every * self.control_dt))
        self._frames: list[np.ndarray] | None = None  # "rgb_array_list": the frames since the last render()
        self._references = episode.ReferenceCache()
        self._renderer: mujoco.Renderer | None = None
        #: ``render_mode="human"``: the passive viewer, paced to real time (its clock and sleep are injectable)
        self.viewer = HumanViewer(self.model, self.data) if self.render_mode == "human" else None
        self._trace: list[np.ndarray] | None = None
        self._trace_every = max(1, int(round(0.02 / self.control_dt)))  # the drawn trace: one point per 20 ms
        self._path_cache: tuple = (None, None)  # (trajectory, its polyline for rendering)
        self.task: Task | None = None
        self.episode: episode.Episode | None = None
        self._k = self._n_steps = 0

    # ---- the Gymnasium surface ----
    @property
    def dt(self) -> float:
        """Control period [s] (= ``control_dt``; Gymnasium's MuJoCo envs call it ``dt``)."""
        return self.control_dt

    @property
    def hold_time(self) -> float:
        return self.settings.hold_time

    @property
    def window(self) -> float | None:
        return self.settings.window

    @property
    def payload_range(self) -> tuple[float, float] | None:
        return self.settings.payload_range

    @property
    def friction_range(self) -> tuple[float, float] | None:
        return self.settings.friction_range

    @property
    def payload_known(self) -> bool:
        return self.settings.payload_known

    @property
    def position_noise(self) -> float:
        return self._noise[0]

    @property
    def velocity_noise(self) -> float:
        return self._noise[1]

    @property
    def noisy(self) -> bool:
        return self._noisy

    @property
    def reward_weights(self) -> dict[str, float]:
        return self.tracking.reward_weights

    def observation_parts(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Split an observation (or a batch of them) into its named parts (copies)."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.observation_space.shape[0]:
            raise ValueError(f"obs must have {self.observation_space.shape[0]} entries, got shape {obs.shape}")
        return {name: obs[..., sl].copy() for name, sl in OBSERVATION_SLICES.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._n_steps = self._k = 0  # a reset that fails leaves the env needing a reset
        self.task = None
        options = episode.check_options(options, self.settings)
        super().reset(seed=validation.seed(seed))
        ep = episode.draw(self.settings, self.np_random, options, self._references)
        self.plant.reset(_ARM, [ep])
        if self.inner_controller is not None:
            self.inner_controller.reset([ep.controller_task] if _batched(self.inner_controller)
                                        else ep.controller_task)
        self.episode, self.task = ep, ep.task
        self._clip_count = 0
        self._tau = np.zeros((1, 4))
        self._trace = [] if self.render_mode is not None else None
        self._n_steps = ep.n_steps
        obs, info = self._observe(None, 0, 0, 0)
        if self.render_mode == "rgb_array_list":
            self._frames = [self._render_rgb()]
        if self.viewer is not None:
            self.viewer.start()
            self.render()
        return obs, info

    def step(self, action):
        if self._k >= self._n_steps:
            raise RuntimeError("call reset() before step()" if self.task is None else
                               "the episode is over (truncated/terminated): call reset()")
        if self._native and type(action) is np.ndarray and action.shape == (4,) and action.dtype in _NATIVE_FLOATS \
                and action.flags.c_contiguous:
            return self._step_native(action)
        a, tau, outside, at_limit = actuation.clip(action, 1, self._effort, single=True)
        clipped = int(outside[0])
        self._clip_count += clipped
        if self.inner_controller is None:
            failed, saturated = self._step_open(tau, bool(at_limit[0]))
        else:
            failed, saturated = self._step_inner(a)
        self._k += 1
        return self._outcome(*self._observe(a, clipped, saturated, failed))

    def _outcome(self, obs: np.ndarray, info: dict[str, Any]):
        """The step's (obs, reward, terminated, truncated, info) from the observation at step ``_k``."""
        terminated = info["termination"] != ""
        truncated = not terminated and self._k >= self._n_steps
        if terminated:
            self._n_steps = self._k  # no step after a termination
        if self.render_mode == "human":
            self.render()
        elif self._frames is not None and self._k % self.render_every == 0:
            self._frames.append(self._render_rgb())
        reward = info["reward_position"] + info["reward_orientation"] + info["reward_effort"]
        return obs, reward, terminated, truncated, info

    def _step_native(self, action: np.ndarray):
        """:meth:`step` without an inner controller or per-step disturbances, in one compiled call
        (:func:`_open_step`): the same bits as the general path."""
        ep, k = self.episode, self._k + 1
        assert ep is not None, "step() after reset()"
        buf, obs = np.empty((1, RECORD_WIDTH)), np.empty((1, OBSERVATION_SIZE), dtype=np.float32)
        self._failed[0] = 0
        code = _open_step(  # type: ignore[call-arg]  # (mypy counts the eight views of the star as too many)
            action, self._effort, self._clipped, self._counts, self.substeps, *self._native_views, ep.reference, k,
            self._failed, self._tau, self.tracking.constants, buf, obs)
        if code < 0:
            actuation.clip(action, 1, self._effort, single=True)  # raises the ValueError naming the entry
        self._k = k
        clipped = int(self._counts[0, 0])
        self._clip_count += clipped
        return self._outcome(obs[0], self._info(buf[0], code, clipped, self.substeps if self._counts[0, 1] else 0))

    # ---- simulation ----
    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model (the plant's: its payload and friction are this episode's)."""
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo state of the arm."""
        return self.plant.data

    def set_state(self, qpos, qvel) -> None:
        """Set MuJoCo's joint state, ``qpos`` (model.nq,) [rad, m] and ``qvel`` (model.nv,) [rad/s, m/s], and
        compute what follows from it (``mj_forward``), as Gymnasium's ``MujocoEnv.set_state``; the episode's time,
        step and reference stay. Under a drive (more dofs than 4: the flex hinges) its encoders restart from this
        state, as at a reset. ``ValueError`` for a wrong shape or a non-finite entry (and nothing is changed)."""
        m, d = self.model, self.data
        qpos, qvel = validation.vec(qpos, "qpos", m.nq), validation.vec(qvel, "qvel", m.nv)
        d.qpos[:], d.qvel[:] = qpos, qvel
        if m.na == 0:
            d.act[:] = None
        mujoco.mj_forward(m, d)
        if self.plant.train is not None:
            self.plant.train.start(_ARM, self.plant.qpos, self.plant.qvel)

    def state_vector(self) -> np.ndarray:
        """MuJoCo's (qpos, qvel) as one fresh array (model.nq + model.nv,), as Gymnasium's ``MujocoEnv``."""
        return np.concatenate([self.data.qpos.flat, self.data.qvel.flat])

    def _step_open(self, tau: np.ndarray, at_limit: bool) -> tuple[int, int]:
        """τ = a·τ_max held for the control period; returns (failure code, saturated physics steps)."""
        self._tau = self.plant.hold(tau, self.substeps)
        return 0, self.substeps if at_limit else 0

    def _step_inner(self, a: np.ndarray) -> tuple[int, int]:
        """The inner controller plus the residual at every physics step."""
        ep = self.episode
        assert ep is not None, "step() after reset()"
        t0 = np.array([ep.start_time + self._k * self.control_dt])
        self._failed[0] = 0
        saturated = self.plant.run_law(self._law, a * self.residual, self.residual_bound, t0, self.substeps, None,
                                       self._failed, self._tau)
        return int(self._failed[0]), int(saturated[0])

    def _observe(self, a, clipped: int, saturated: int, failed: int):
        """(obs, info) of the current state: :func:`scara_gym.tracking.observe` for N = 1."""
        ep, k = self.episode, self._k
        assert ep is not None, "step() after reset()"
        warned = self.plant.warned()
        noise = self.np_random.normal(0.0, 1.0, (1, 8)) if self._noisy else None
        self._failed[0] = failed
        out = observe(self.tracking, self._q_row, self._qd_row, ep.reference[k:k + 1], a, self._failed, self._tau,
                      warned, _TRUE, noise, self._stds, _TRUE, self._measured, self.plant.seen)
        return out.obs[0], self._info(out.buffer[0], int(out.code[0]), clipped, saturated)

    def _info(self, row: np.ndarray, code: int, clipped: int, saturated: int) -> dict[str, Any]:
        """``info`` at step ``_k`` from its step buffer ``row`` and termination ``code``; the drawn trace's point."""
        ep, k = self.episode, self._k
        assert ep is not None, "step() after reset()"
        info = info_of_one(row, code, ep.start_time + k * self.control_dt, (clipped, self._clip_count, saturated),
                           (ep.payload_mass, ep.friction_scale, bool(self.plant.carrying[0])))
        if ep.drive is not None:
            info["drive_friction"], info["drive_gain_error"] = ep.drive.friction_factor, ep.drive.gain_error.copy()
        if self._trace is not None and k % self._trace_every == 0:
            self._trace.append(info["x"][:3])
        return info

    # ---- rendering ----
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        if self.render_mode == "human":
            return self._render_human()
        if self.render_mode == "rgb_array_list":
            frames = [] if self._frames is None else self._frames  # (none before the first reset)
            if self._frames is not None:
                self._frames = []
            return frames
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
        assert self.episode is not None, "render() after reset()"
        traj = self.episode.trajectory
        if self._path_cache[0] is not traj:
            self._path_cache = (traj, traj.sample(np.linspace(0.0, traj.duration, 400))[0][:, :3])
        return self._path_cache[1]

    def _render_human(self) -> None:
        """Show the state in the viewer at its real time, k·dt [s] after the episode start (a ``RuntimeError``
        naming MUJOCO_GL and DISPLAY if no window can open)."""
        assert self.viewer is not None, "render_mode='human' has a viewer"
        self.viewer.show(self._k * self.control_dt)

    def close(self) -> None:
        """Free the renderer and close the viewer (waiting for its thread); safe twice or before any render."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self.viewer is not None:
            self.viewer.close()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not travel; rebuilt lazily (the viewer drops its window itself)
        for name in _VIEWS:  # views of the plant's state: bound again to the unpickled plant
            del state[name]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    def _bind_views(self) -> None:
        """The plant's (1, 4) state rows read at every step, held once (:data:`_VIEWS`)."""
        self._q_row, self._qd_row = self.plant.q_true, self.plant.qd_true
        plant = self.plant
        #: what :func:`_open_step` reads of MuJoCo and the plant, bound once
        views = (plant.ctrl, plant.warning_counts, plant.warning_baseline, self._q_row, self._qd_row)
        self._native_views: tuple[Any, ...] = () if plant.native is None else (*plant.native, *views)
        #: one compiled call a step (:meth:`_step_native`): no inner controller, measurement noise or per-step
        #: disturbance, and mj_step's address found in this process
        self._native = self.inner_controller is None and not self._noisy and not plant.per_step and \
            plant.native is not None


_VIEWS = ("_q_row", "_qd_row", "_native_views", "_native")
_ARM = np.zeros(1, dtype=np.int64)  # the single env's arm index in its plant (N = 1)
_TRUE = np.ones(1, dtype=bool)  # its one arm stepped, and draws its measurement
_NATIVE_FLOATS = (np.dtype(np.float64), np.dtype(np.float32))  # actions the compiled step takes as they are


@jit
def _open_step(action, effort, clipped, counts, nstep, function, model, data, ctrl, warnings, baseline, q, qd,
               reference, k, failed, tau, constants, buf, obs) -> int:
    """One arm's step in one call: ``action`` (4,) checked and clipped (:func:`actuation.clip_rows`), τ = a·τ_max
    held for ``nstep`` physics steps (``function``, ``model``, ``data``: :attr:`Plant.native`), MuJoCo's divergence
    ``warnings`` counted against ``baseline``, the observation against ``reference`` row ``k``
    (:func:`tracking.observe_rows` without noise). Returns the termination code, −1 (and nothing stepped) if an
    entry of the action is not finite."""
    if not clip_rows(action.reshape((1, 4)), effort, clipped, counts):
        return -1
    for j in range(4):
        ctrl[0, j] = clipped[1, 0, j]
        tau[0, j] = clipped[1, 0, j]
    for _ in range(nstep):
        mj_step(function, model, data)
    total = 0
    for w in range(warnings.shape[0]):
        total += warnings[w]
    warned, one, code = np.empty(1, dtype=np.bool_), np.ones(1, dtype=np.bool_), np.empty(1, dtype=np.int64)
    warned[0] = total != baseline[0]
    none = np.zeros((0, 8))  # no noise and no memory (tracking's NO_ROWS would be a read-only global here)
    observe_rows(q, qd, reference[k:k + 1], clipped[0], failed, tau, warned, one, none, np.zeros(2), one, none, none,
                 constants, buf, code, obs)
    return code[0]


def substeps(control_dt: float) -> int:
    """Physics steps per control period; ``ValueError`` unless ``control_dt`` is a whole multiple of 1 ms."""
    return mjcf.physics_steps(control_dt, "control_dt")


def _fps(period: float) -> float | int:
    """Frames per second of one frame every ``period`` [s]: an int when it is whole (to 1e-9)."""
    fps = 1.0 / period
    return int(round(fps)) if abs(fps - round(fps)) < 1e-9 else fps


def _batched(controller) -> bool:
    """True for a controller over arrays of arms (``batched = True``: reset with a list of tasks, called with
    (N,) times and (N, 4) states)."""
    return bool(getattr(controller, "batched", False))


def _robot(params: ScaraParams | None, payload_mass: float | None) -> ScaraParams:
    """The simulated robot: ``params`` with the payload given in one place (the kwarg or the params)."""
    if params is not None and not isinstance(params, ScaraParams):
        raise ValueError(f"params must be a ScaraParams, got {type(params).__name__}")
    if payload_mass is None:
        return params if params is not None else ScaraParams()
    mass = bounded(payload_mass, "payload_mass")
    if params is not None and params.payload_mass != mass:
        raise ValueError(f"payload_mass={mass:g} kg disagrees with params.payload_mass={params.payload_mass:g} kg: "
                         "give the payload in one place")
    return (params or ScaraParams()).with_payload(mass)


def _trajectory(trajectory, params: ScaraParams) -> Trajectory | None:
    """The fixed path of every episode, or None for a new random path per episode."""
    if isinstance(trajectory, str) and trajectory == "random":
        return None
    if trajectory is None or (isinstance(trajectory, str) and trajectory == "report"):
        return report_trajectory(params)
    if isinstance(trajectory, Trajectory):
        trajectory.check_reachable(params)
        return trajectory
    if isinstance(trajectory, str | Path):
        return load_path(trajectory, params=params)
    raise ValueError("trajectory must be None, 'report', 'random', a Trajectory or a TOML path file, "
                     f"got {type(trajectory).__name__}")


def _inner(controller):
    if controller is not None and not isinstance(controller, InnerController):
        raise ValueError("inner_controller must have reset(task) and __call__(t, q, qd) -> tau")
    return controller


def _law(controller):
    """The inner controller as a law of N arms, τ(t (N,), q (N, 4), q̇ (N, 4)): itself when batched, else
    :class:`_OneArm` around it."""
    if controller is None or _batched(controller):
        return controller
    return _OneArm(controller)


class _OneArm:
    """A per-arm inner controller called with arm 0's time and (4,) state (the single env's one arm); pickled and
    copied with the env, as the controller it holds."""

    def __init__(self, controller) -> None:
        self.controller = controller

    def __call__(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray):
        return self.controller(float(t[0]), q[0], qd[0])


def _residual(scale, params: ScaraParams) -> tuple[float | tuple, np.ndarray]:
    """(ρ as given, ρ·τ_max as a (4,) array) for one number or four."""
    if np.ndim(scale) == 0:
        rho = bounded(scale, "residual_scale")
        return rho, rho * params.effort
    try:
        scales = tuple(bounded(v, "residual_scale") for v in scale)
    except TypeError:
        raise ValueError(f"residual_scale must be one number or four, got {scale!r}") from None
    if len(scales) != 4:
        raise ValueError(f"residual_scale must be one number or four, got {scale!r}")
    return scales, np.array(scales) * params.effort


def _headroom(headroom, inner, params: ScaraParams) -> tuple[float | None, np.ndarray]:
    """(h as given, the residual's bound h·τ_max (4,); +inf without one, and for h = 1, whose cut is the clip to
    ±τ_max itself, counted as saturated where the clip is); ValueError without an inner controller, which has no
    residual to cut."""
    if headroom is None:
        return None, np.full(4, np.inf)
    h = bounded(headroom, "residual_headroom")
    if inner is None:
        raise ValueError(f"residual_headroom needs an inner_controller (it cuts the residual), got {headroom!r}")
    return h, (h * params.effort if h < 1.0 else np.full(4, np.inf))


def _noise_std(value, name: str) -> float:
    std = positive(value, name, allow_zero=True)
    if std > MAX_MEASUREMENT_NOISE:
        raise ValueError(f"{name} must be at most {MAX_MEASUREMENT_NOISE:g} (the measured state would leave the "
                         f"observation space), got {std:g}")
    return std


def _flag(value, name: str) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _render_mode(mode, modes) -> str | None:
    if mode is not None and mode not in modes:
        raise ValueError(f"render_mode must be None or one of {modes}, got {mode!r}")
    return mode


def _image_size(value, name: str) -> int:
    size = positive(value, name)
    if size != int(size) or not 1 <= size <= MAX_IMAGE_SIZE:
        raise ValueError(f"{name} must be a whole number of pixels in [1, {MAX_IMAGE_SIZE}], got {value!r}")
    return int(size)


def _camera(camera, model: mujoco.MjModel) -> str:
    names = [model.camera(i).name for i in range(model.ncam)]
    if camera not in names:
        raise ValueError(f"camera must be one of the model's cameras {names}, got {camera!r}")
    return camera


def _drive(drive, drive_range, params: ScaraParams) -> Drive | DriveRange | None:
    """The drive of every episode (a ``Drive``), the range each episode's is drawn from, or None (ideal), each
    checked against the robot (``ValueError`` naming the field)."""
    if drive is not None and drive_range is not None:
        raise ValueError("give drive or drive_range, not both")
    if drive_range is not None:
        result: Drive | DriveRange = drives.resolve_range(drive_range)
    else:
        result = drive if isinstance(drive, DriveRange) else drives.resolve(drive)
    lightest = params.with_payload(0.0)  # the lightest arm has the highest modes
    if isinstance(result, DriveRange):
        drives.check_range_for(result, lightest)  # every drive it can draw, not only its ends
    else:
        drives.check_for(result, lightest)
    return None if isinstance(result, Drive) and result.is_ideal else result


def _check_delays(d: disturbances.Disturbances, drive: Drive | DriveRange | None) -> None:
    """``torque_delay`` and a drive's ``action_delay`` share one delay line: their sum at most torque_delay's bound."""
    action = 0 if drive is None else (drive.low if isinstance(drive, DriveRange) else drive).action_delay
    longest = int(round(disturbances.MAX_TORQUE_DELAY / mjcf.PHYSICS_DT))
    if d.delay_steps + action > longest:
        raise ValueError(f"torque_delay ({d.delay_steps} steps) plus the drive's action_delay ({action}) must be at "
                         f"most {longest} physics steps")


def _range(value, name: str) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be None or a pair (low, high), got {value!r}")
    try:
        first, second = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be None or a pair (low, high), got {value!r}") from None
    lo, hi = bounded(first, f"{name}[0]", name), bounded(second, f"{name}[1]", name)
    if lo > hi:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo, hi
