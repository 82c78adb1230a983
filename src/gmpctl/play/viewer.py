"""A trained policy live in MuJoCo's interactive viewer, commanded from the keyboard.

The task is the policy's own (its artifact's config) without randomisation, as in
:mod:`gmpctl.locomotion.rollout`, with one environment. Every frame of the viewer is one
policy step at the control rate (real time): the command of :class:`KeyboardCommand` is
set, the policy acts, and environment 0's state is copied into a separate ``MjData`` the
viewer shows (the batch's own data stays the simulation's). Under GMP guidance the
reference keypoints the policy is shown are drawn as green spheres (placed at the robot's
base and heading, as :func:`~gmpctl.locomotion.rollout.reference_markers` does). A fall
resets the environment; closing the window ends the session.

Keys (GLFW codes, as ``mujoco.viewer`` passes them; letters are the viewer's own):
up/down vx +-0.1 m/s, ``,``/``.`` vy +-0.1 m/s (left/right), left/right yaw rate
+-0.1 rad/s, space zero; every command is clipped to the task's command ranges.

:class:`ViewerSession` is the per-frame step without a window (testable headless);
:func:`run_viewer` the window loop around it. mujoco is imported only when used.
"""

from __future__ import annotations

import copy
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from gmpctl.core.commands import CommandConfig
from gmpctl.core.errors import InputError
from gmpctl.core.store import Artifact, ArtifactStore

#: GLFW key codes (``glfw.KEY_*``).
KEY_SPACE, KEY_COMMA, KEY_PERIOD = 32, 44, 46
KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 262, 263, 264, 265
#: Change of a command component per key press (m/s, rad/s).
STEP = 0.1
#: Key -> (component, sign): 0 vx, 1 vy, 2 yaw rate.
KEYMAP: dict[int, tuple[int, float]] = {
    KEY_UP: (0, 1.0),
    KEY_DOWN: (0, -1.0),
    KEY_COMMA: (1, 1.0),
    KEY_PERIOD: (1, -1.0),
    KEY_LEFT: (2, 1.0),
    KEY_RIGHT: (2, -1.0),
}
HELP = "up/down vx, ,/. vy, left/right yaw, space stop"
#: Reference keypoint markers: sphere radius (m) and colour.
MARKER_RADIUS = 0.03
MARKER_RGBA = (0.1, 0.9, 0.2, 0.8)
#: Seconds to wait for the viewer window before giving up.
LAUNCH_TIMEOUT_S = 30.0
#: Behind real time by more than this (s), the pacing restarts instead of catching up.
MAX_LAG_S = 0.25
NO_DISPLAY = "gmpctl play --viewer: no display ({}); run it on a desktop or use --video instead"


class KeyboardCommand:
    """The velocity command ``(vx, vy, yaw rate)`` the keys set, within ``[low, high]``.

    :meth:`press` runs on the viewer's thread and the loop reads :attr:`value` on its own:
    the command is replaced as a whole tuple, never changed in place."""

    def __init__(
        self,
        low: Sequence[float],
        high: Sequence[float],
        initial: Sequence[float] = (0.0, 0.0, 0.0),
        step: float = STEP,
    ) -> None:
        if len(low) != 3 or len(high) != 3 or any(a > b for a, b in zip(low, high, strict=True)):
            raise InputError(f"command ranges {low} .. {high}: expected 3 ranges low <= high")
        self.low = tuple(float(v) for v in low)
        self.high = tuple(float(v) for v in high)
        self.step = step
        if len(initial) != 3:
            raise InputError(f"command {tuple(initial)}: expected vx, vy, yaw rate")
        self.value: tuple[float, float, float] = self._clip(initial)

    @classmethod
    def from_config(
        cls, config: CommandConfig, initial: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> KeyboardCommand:
        """Within the ranges of a task's ``commands``."""
        return cls(config.low.tolist(), config.high.tolist(), initial)

    def _clip(self, values: Sequence[float]) -> tuple[float, float, float]:
        c = [
            round(min(max(float(v), lo), hi), 6)
            for v, lo, hi in zip(values, self.low, self.high, strict=True)
        ]
        return c[0], c[1], c[2]

    def press(self, key: int) -> bool:
        """Apply a key; whether it is one of the command keys."""
        if key == KEY_SPACE:
            self.value = self._clip((0.0, 0.0, 0.0))
            return True
        if key not in KEYMAP:
            return False
        axis, sign = KEYMAP[key]
        new = list(self.value)
        new[axis] += sign * self.step
        self.value = self._clip(new)
        return True

    def text(self) -> str:
        vx, vy, yaw = self.value
        return f"vx {vx:+.1f} m/s  vy {vy:+.1f} m/s  yaw {yaw:+.1f} rad/s"


class ViewerSession:
    """One environment running a policy, mirrored into :attr:`data` for display."""

    def __init__(
        self,
        store: ArtifactStore,
        art: Artifact,
        *,
        seed: int = 0,
        initial: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        import mujoco

        from gmpctl.locomotion import eval_env, load_policy

        self._mujoco = mujoco
        self.env = eval_env(store, art, 1, seed=seed)
        self.policy = load_policy(art, self.env)
        task = self.env.config
        self.keys = KeyboardCommand.from_config(task.commands, initial)
        self.dt = float(self.env.dt)
        # the display's own model: the viewer's UI may change its options
        self.model = copy.copy(self.env.scene.model)
        self.data = mujoco.MjData(self.model)
        self.markers: np.ndarray | None = None
        """``(K, 3)`` world positions of the reference keypoints (GMP), or None."""
        self.steps = 0
        self.falls = 0
        self._restart()
        self._show(None)

    def _restart(self) -> None:
        """The keyboard's command and the reference anchored to the robot's state (a reset
        draws a random command and steps the reference with it)."""
        env = self.env
        env.command[:] = torch.tensor(self.keys.value)
        if env.reference is not None:
            env.reference.anchor(torch.arange(1), env.features())
            env.ref_next = env.reference.advance(env.command)
        env.to_resample[:] = 10**9

    def step(self) -> bool:
        """One policy step under the current command, then the display state; whether the
        robot fell (the environment is then reset)."""
        env = self.env
        env.command[:] = torch.tensor(self.keys.value)
        shown = env.reference.raw()[0].numpy().copy() if env.reference is not None else None
        with torch.no_grad():
            obs = env.get_observations()
            _, _, done, _ = env.step(self.policy(obs["policy"]))
        env.to_resample[:] = 10**9
        self.steps += 1
        fell = bool(done[0])
        if fell:
            self.falls += 1
            self._restart()
            shown = None  # the reference after the reset, not the one before the fall
        self._show(shown)
        return fell

    def _show(self, reference: np.ndarray | None) -> None:
        env = self.env
        self.data.qpos[:] = env.backend.qpos()[0]
        self.data.qvel[:] = env.backend.qvel()[0]
        self.data.time = self.steps * self.dt
        self._mujoco.mj_forward(self.model, self.data)
        if env.reference is None:
            self.markers = None
            return
        raw = reference if reference is not None else env.reference.raw()[0].numpy()
        self.markers = self._reference_keypoints(raw)

    def _reference_keypoints(self, raw: np.ndarray) -> np.ndarray:
        from gmpctl.core.heading import rotate_from_heading

        assert self.env.reference is not None
        layout = self.env.reference.layout
        k = len(layout.keypoint_names)
        rel = np.asarray(raw[layout.slices["p_key"]], dtype=np.float64).reshape(1, k, 3)
        quat = self.env.base_quat[:1].double().numpy()
        pos = self.env.base_pos[0].double().numpy()
        return np.asarray(rotate_from_heading(rel, quat)[0] + pos)

    def draw_markers(self, scene: Any) -> int:
        """Put the reference keypoints into ``scene`` (an ``MjvScene``, the viewer's
        ``user_scn``) as spheres; how many."""
        mujoco = self._mujoco
        markers = self.markers if self.markers is not None else np.zeros((0, 3))
        n = min(len(markers), int(scene.maxgeom))
        size = np.array([MARKER_RADIUS, 0.0, 0.0])
        mat = np.eye(3).flatten()
        rgba = np.array(MARKER_RGBA, dtype=np.float32)
        for i in range(n):
            mujoco.mjv_initGeom(
                scene.geoms[i], mujoco.mjtGeom.mjGEOM_SPHERE, size, markers[i], mat, rgba
            )
        scene.ngeom = n
        return n

    def texts(self) -> tuple[str, str]:
        """The overlay: labels and values."""
        vx, vy, yaw = self.keys.value
        labels = "vx\nvy\nyaw rate\nfalls\nkeys"
        values = f"{vx:+.1f} m/s\n{vy:+.1f} m/s\n{yaw:+.1f} rad/s\n{self.falls}\n{HELP}"
        return labels, values


def display_problem() -> str | None:
    """Why a viewer window cannot open here, or None (as far as can be told before)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "DISPLAY and WAYLAND_DISPLAY are unset"
    try:
        import glfw
    except Exception as exc:  # the GLFW library is missing
        return f"GLFW: {exc}"
    if sys.platform == "darwin":
        return None  # GLFW belongs to mjpython's UI thread; launch_passive says if it is absent
    reporting = glfw.ERROR_REPORTING
    glfw.ERROR_REPORTING = "ignore"  # no warning on stderr: the error is read back below
    try:
        ok = glfw.init()
        error = glfw.get_error()[1] if not ok else None
    finally:
        glfw.ERROR_REPORTING = reporting
    if not ok:
        said = error.decode(errors="replace") if isinstance(error, bytes) else str(error or "")
        return f"GLFW: {said or 'glfw.init() failed'}"
    return None


def check_display() -> None:
    """Raise :class:`InputError` when no viewer window can open."""
    problem = display_problem()
    if problem is not None:
        raise InputError(NO_DISPLAY.format(problem))


def open_viewer(
    model: Any,
    data: Any,
    key_callback: Callable[[int], object],
    *,
    launch: Callable[..., Any] | None = None,
    timeout_s: float = LAUNCH_TIMEOUT_S,
) -> Any:
    """``mujoco.viewer.launch_passive``; a window that fails to open is an
    :class:`InputError` (launch_passive itself would wait forever for it)."""
    if launch is None:
        import mujoco.viewer

        launch = mujoco.viewer.launch_passive
    result: list[Any] = []
    failed: list[BaseException] = []
    hook = threading.excepthook

    def capture(args: threading.ExceptHookArgs) -> None:
        failed.append(args.exc_value or RuntimeError("the viewer thread failed"))

    def start() -> None:
        try:
            result.append(launch(model, data, key_callback=key_callback))
        except BaseException as exc:
            failed.append(exc)

    threading.excepthook = capture  # the viewer's own thread fails silently otherwise
    try:
        starter = threading.Thread(target=start, name="gmpctl-viewer-start", daemon=True)
        starter.start()
        deadline = time.monotonic() + timeout_s
        while not result and not failed and time.monotonic() < deadline:
            starter.join(0.05)
    finally:
        threading.excepthook = hook
    if result:
        return result[0]
    why = f"{type(failed[0]).__name__}: {failed[0]}" if failed else f"no window in {timeout_s:g} s"
    raise InputError(NO_DISPLAY.format(f"the viewer did not start: {why}".replace("\n", " ")))


def run_viewer(
    store: ArtifactStore,
    art: Artifact,
    *,
    seed: int = 0,
    initial: Sequence[float] = (0.0, 0.0, 0.0),
    launch: Callable[..., Any] | None = None,
) -> dict[str, Any]:
    """Run the policy live in the viewer until its window closes (or Ctrl+C); a summary."""
    import mujoco

    if launch is None:
        check_display()
    session = ViewerSession(store, art, seed=seed, initial=initial)
    handle = open_viewer(session.model, session.data, session.keys.press, launch=launch)
    has_texts = hasattr(handle, "set_texts")  # older mujoco: stderr
    shown: tuple[str, str] | None = None
    began = time.perf_counter()
    try:
        due = time.perf_counter()
        while handle.is_running():
            with handle.lock():
                session.step()
                if handle.user_scn is not None:
                    session.draw_markers(handle.user_scn)
            texts = session.texts()
            if texts != shown:  # outside the lock: set_texts may take it itself
                shown = texts
                if has_texts:
                    handle.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, *texts))
                else:
                    print(f"command: {session.keys.text()}", file=sys.stderr)
            handle.sync()
            due += session.dt
            lag = due - time.perf_counter()
            if lag > 0:
                time.sleep(lag)
            elif lag < -MAX_LAG_S:
                due = time.perf_counter()
    except KeyboardInterrupt:
        pass
    finally:
        handle.close()
    return {
        "steps": session.steps,
        "seconds": round(session.steps * session.dt, 2),
        "wall_seconds": round(time.perf_counter() - began, 2),
        "falls": session.falls,
        "command": list(session.keys.value),
    }
