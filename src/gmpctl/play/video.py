"""Kinematic replay of motion on the robot in MuJoCo, written as an mp4."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.robot_profile import RobotProfile

os.environ.setdefault("MUJOCO_GL", "egl")


def write_video(
    motion: Motion,
    profile: RobotProfile,
    path: Path,
    *,
    width: int = 640,
    height: int = 480,
    azimuth: float = 120.0,
    distance: float = 3.2,
    on_frame: Callable[[int], None] | None = None,
    markers: np.ndarray | None = None,
    fps: float = 25.0,
) -> int:
    """Replay ``motion`` (base pose + joints; locked joints at their profile values) to mp4.

    The camera follows the base at a fixed azimuth; ``markers (T, M, 3)`` (world, m) are
    drawn as green dots (a policy's reference keypoints). Every ``video_stride(motion.fps,
    fps)``-th frame is rendered (a 50 Hz clip at 25 fps: every second one; rendering the
    robot's meshes is what costs, about 8 frames/s on a CPU), in real time. Returns the
    number of frames written. The file is written next to ``path`` and renamed into place
    when complete.
    """
    import mujoco

    from gmpctl.core.robot_model import load_mujoco_model, mujoco_index

    if path.suffix.lower() != ".mp4":
        raise InputError(f"--video {path}: expected a file name ending in .mp4")
    model = load_mujoco_model(profile)
    index = mujoco_index(profile, model)
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.distance, camera.elevation, camera.azimuth = distance, -12.0, azimuth
    stride = video_stride(motion.fps, fps)
    frames = range(0, motion.n_frames, stride)
    with (
        _atomic_mp4(path, motion.fps / stride) as writer,
        mujoco.Renderer(model, height, width) as renderer,
    ):
        for f in frames:
            data.qpos[:] = index.qpos(motion.base_pos[f], motion.base_quat[f], motion.joint_pos[f])
            mujoco.mj_kinematics(model, data)
            camera.lookat[:] = [motion.base_pos[f][0], motion.base_pos[f][1], 0.6]
            renderer.update_scene(data, camera)
            if markers is not None:
                _draw_markers(renderer.scene, markers[f])
            writer.append_data(renderer.render())
            if on_frame:
                on_frame(f)
    return len(frames)


@contextmanager
def _atomic_mp4(path: Path, fps: float) -> Iterator[Any]:
    """An imageio mp4 writer on ``path``'s ``.part.mp4`` twin, renamed to ``path`` when the
    block completes and deleted when it raises."""
    import imageio.v2 as imageio

    part = path.with_name(path.stem + ".part.mp4")
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = imageio.get_writer(part, fps=fps, codec="libx264", quality=7, macro_block_size=8)
    try:
        yield writer
    except BaseException:
        writer.close()
        part.unlink(missing_ok=True)
        raise
    writer.close()
    os.replace(part, path)


def video_stride(motion_fps: float, video_fps: float) -> int:
    """Frames of a ``motion_fps`` clip per video frame at (about) ``video_fps``."""
    if video_fps <= 0:
        raise InputError(f"--video-fps {video_fps}: expected a positive frame rate")
    return max(1, round(motion_fps / video_fps))


def _draw_markers(scene: object, points: np.ndarray) -> None:
    """Green spheres at ``points (M, 3)`` added to a MuJoCo scene."""
    import mujoco

    eye = np.eye(3).flatten()
    for p in points:
        if scene.ngeom >= scene.maxgeom:  # type: ignore[attr-defined]
            return
        geom = scene.geoms[scene.ngeom]  # type: ignore[attr-defined]
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([0.03, 0, 0]),
            p,
            eye,
            np.array([0.1, 0.9, 0.2, 1.0], dtype=np.float32),
        )
        scene.ngeom += 1  # type: ignore[attr-defined]
