"""Headless pictures of the robot: a PNG of any configuration (the report's Fig. 2.2) and videos of episodes.

Set ``MUJOCO_GL=egl`` before the first ``import mujoco`` to render without a display. Videos need the ``plots``
extra (imageio with ffmpeg for MP4; GIF works with imageio alone).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from scara_gym.mjcf import load_model
from scara_gym.params import ScaraParams
from scara_gym.validation import vec


def add_path(scene: mujoco.MjvScene, points: np.ndarray, rgba: Sequence[float] = (0.1, 0.6, 0.2, 1.0),
             width: float = 2.0) -> None:
    """Append a polyline through ``points`` (N, 3) [m] to ``scene`` as line geoms (as many as fit)."""
    pts = np.asarray(points, dtype=np.float64)
    color = np.asarray(rgba, dtype=np.float32)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), color)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
        scene.ngeom += 1


def render_configuration(q: Sequence[float], params: ScaraParams | None = None, filename: str | Path | None = None,
                         width: int = 640, height: int = 480, camera: str = "overview",
                         path: np.ndarray | None = None) -> np.ndarray:
    """An RGB image (H, W, 3) of the robot at joint configuration ``q``; written as PNG if ``filename`` is given."""
    p = params or ScaraParams()
    qv = vec(q, "q")
    model = load_model(p)
    data = mujoco.MjData(model)
    data.qpos[:] = qv
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=camera)
        if path is not None:
            add_path(renderer.scene, path)
        image = renderer.render().copy()
    if filename is not None:
        write_png(filename, image)
    return image


def write_png(filename: str | Path, image: np.ndarray) -> None:
    """Write an RGB uint8 image as PNG (stdlib zlib; no imaging library needed), atomically."""
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must have shape (H, W, 3), got {img.shape}")
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, payload: bytes) -> bytes:
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", zlib.crc32(tag + payload))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + \
        chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    path = Path(filename)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(png)
    tmp.replace(path)


def save_video(frames: Iterable[np.ndarray], filename: str | Path, fps: float = 25.0) -> Path:
    """Write frames as an MP4 (``.mp4``) or a GIF (``.gif``); needs imageio (the ``plots`` extra)."""
    try:
        import imageio.v3 as iio
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError("save_video needs imageio: pip install 'scara-gym[plots]'") from exc
    path = Path(filename)
    if path.suffix not in (".mp4", ".gif"):
        raise ValueError(f"filename must end in .mp4 or .gif, got {path.name!r}")
    stack = np.stack(list(frames))
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    if path.suffix == ".gif":
        iio.imwrite(tmp, stack, duration=1000.0 / fps, loop=0)
    else:
        iio.imwrite(tmp, stack, fps=fps, codec="libx264")
    tmp.replace(path)
    return path


@dataclass(frozen=True)
class Recording:
    """A video written by :func:`record`: its file, its frames and the simulated times they show."""

    path: Path
    frames: int
    fps: float  #: frames per second of playback
    sim_start: float  #: simulated time of the first frame [s]
    sim_end: float  #: simulated time of the last frame [s]
    ended: str  #: why the episode stopped: "end" (truncated), a termination reason, or "max_frames"

    @property
    def play_s(self) -> float:
        """How long the video plays: frames / fps [s]."""
        return self.frames / self.fps

    @property
    def sim_s(self) -> float:
        """The simulated time it shows, from its first frame to its last [s]."""
        return self.sim_end - self.sim_start

    def timing(self) -> str:
        """ "376 frames at 25 fps = 15.04 s of video, showing t = 0.00–15.00 s simulated (15.00 s, ×1.00 real
        time)", and why it stopped when the episode did not run to its end."""
        speed = f"×{self.sim_s / self.play_s:.2f} real time" if self.play_s > 0 else "no playback"
        stop = "" if self.ended == "end" else f"; stopped by {self.ended}"
        return (f"{self.frames} frames at {self.fps:g} fps = {self.play_s:.2f} s of video, showing "
                f"t = {self.sim_start:.2f}–{self.sim_end:.2f} s simulated ({self.sim_s:.2f} s, {speed}){stop}")

    def describe(self) -> str:
        """One line: the file's name and its :meth:`timing`."""
        return f"{self.path.name}: {self.timing()}"


def record(env, policy, filename: str | Path, fps: float = 25.0, max_frames: int = 2000,
           seed: int | None = None) -> Recording:
    """Roll ``policy(obs, info) -> action`` in an ``rgb_array`` env, render every round(1/(fps·control_dt))-th
    step and save the frames as a video played at ``fps``: real time when 1/fps is a whole number of control
    periods (the :class:`Recording` tells the playing and simulated times either way)."""
    if env.unwrapped.render_mode != "rgb_array":
        raise ValueError("record_episode needs an env made with render_mode='rgb_array'")
    every = max(1, int(round(1.0 / (fps * env.unwrapped.control_dt))))
    obs, info = env.reset(seed=seed)
    frames, times, k, ended = [env.render()], [float(info["t"])], 0, "max_frames"
    while len(frames) < max_frames:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        k += 1
        if k % every == 0:
            frames.append(env.render())
            times.append(float(info["t"]))
        if terminated or truncated:
            ended = str(info["termination"]) if terminated else "end"
            break
    path = save_video(frames, filename, fps)
    return Recording(path, len(frames), float(fps), times[0], times[-1], ended)


def record_episode(env, policy, filename: str | Path, fps: float = 25.0, max_frames: int = 2000,
                   seed: int | None = None) -> Path:
    """:func:`record`, returning only the video's path."""
    return record(env, policy, filename, fps, max_frames, seed).path
