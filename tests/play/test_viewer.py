"""The live viewer: keyboard commands, the per-frame step (headless), the window loop
around it with a stand-in viewer, and failing to open a window."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import pytest
import torch

from gmpctl.core.commands import CommandConfig
from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.play import viewer as v
from helpers import gmpctl, one_json

TINY = ("--max-iterations", "2", "--num-envs", "8", "--threads", "1")
G1 = CommandConfig.from_profile("unitree_g1")  # vx 0..1.5, vy and yaw -0.3..0.3
KEYPOINTS = len(load_robot_profile("unitree_g1").keypoints)


# ------------------------------------------------------------------ keyboard


def test_keys_step_the_command_by_a_tenth() -> None:
    keys = v.KeyboardCommand.from_config(G1)
    assert keys.value == (0.0, 0.0, 0.0)
    for key, expected in (
        (v.KEY_UP, (0.1, 0.0, 0.0)),
        (v.KEY_UP, (0.2, 0.0, 0.0)),
        (v.KEY_DOWN, (0.1, 0.0, 0.0)),
        (v.KEY_COMMA, (0.1, 0.1, 0.0)),
        (v.KEY_PERIOD, (0.1, 0.0, 0.0)),
        (v.KEY_PERIOD, (0.1, -0.1, 0.0)),
        (v.KEY_LEFT, (0.1, -0.1, 0.1)),
        (v.KEY_RIGHT, (0.1, -0.1, 0.0)),
        (v.KEY_RIGHT, (0.1, -0.1, -0.1)),
        (v.KEY_SPACE, (0.0, 0.0, 0.0)),
    ):
        assert keys.press(key) is True
        assert keys.value == pytest.approx(expected, abs=1e-9)


def test_keys_are_clipped_to_the_command_ranges() -> None:
    keys = v.KeyboardCommand.from_config(G1)
    keys.press(v.KEY_DOWN)  # vx may not go below 0 on the G1
    assert keys.value == (0.0, 0.0, 0.0)
    for _ in range(30):
        for key in (v.KEY_UP, v.KEY_COMMA, v.KEY_LEFT):
            keys.press(key)
    assert keys.value == pytest.approx((1.5, 0.3, 0.3))
    for _ in range(30):
        for key in (v.KEY_PERIOD, v.KEY_RIGHT):
            keys.press(key)
    assert keys.value == pytest.approx((1.5, -0.3, -0.3))
    # the values stay exact tenths, not accumulated float error
    keys.press(v.KEY_DOWN)
    assert keys.value[0] == 1.4


def test_stop_is_the_nearest_command_to_zero_and_other_keys_are_ignored() -> None:
    keys = v.KeyboardCommand((0.5, -0.2, -0.1), (1.0, 0.2, 0.1), initial=(3.0, 1.0, -1.0))
    assert keys.value == (1.0, 0.2, -0.1)  # the initial command is clipped too
    assert keys.press(ord("C")) is False and keys.value == (1.0, 0.2, -0.1)
    keys.press(v.KEY_SPACE)
    assert keys.value == (0.5, 0.0, 0.0)
    assert "vx +0.5 m/s" in keys.text()
    with pytest.raises(InputError):
        v.KeyboardCommand((1.0, 0.0, 0.0), (0.0, 0.0, 0.0))


# ------------------------------------------------------------------ no window


def test_no_display_is_an_input_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(v.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert "DISPLAY" in (v.display_problem() or "")
    with pytest.raises(InputError, match=r"no display.*--video"):
        v.check_display()


def test_a_display_glfw_cannot_open_is_an_input_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import glfw

    monkeypatch.setattr(v.sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":4711")
    monkeypatch.setattr(glfw, "init", lambda: False)
    monkeypatch.setattr(glfw, "get_error", lambda: (65550, b"X11: Failed to open display :4711"))
    with pytest.raises(InputError) as caught:
        v.check_display()
    assert str(caught.value) == (
        "gmpctl play --viewer: no display (GLFW: X11: Failed to open display :4711); "
        "run it on a desktop or use --video instead"
    )
    assert glfw.ERROR_REPORTING != "ignore"  # restored


def test_a_viewer_that_fails_to_start_is_an_input_error() -> None:
    def refuses(*_: Any, **__: Any) -> Any:
        raise RuntimeError("launch_passive requires mjpython")

    with pytest.raises(InputError, match="mjpython"):
        v.open_viewer(None, None, print, launch=refuses)

    def fails_in_its_thread(*_: Any, **__: Any) -> Any:
        # launch_passive's own thread dies (GLFW) and launch_passive then waits forever
        def window() -> None:
            raise RuntimeError("could not initialize GLFW")

        threading.Thread(target=window, daemon=True).start()
        threading.Event().wait()

    with pytest.raises(InputError, match="could not initialize GLFW"):
        v.open_viewer(None, None, print, launch=fails_in_its_thread, timeout_s=20)

    def never(*_: Any, **__: Any) -> Any:
        threading.Event().wait()

    with pytest.raises(InputError, match=r"no window in 0\.2 s"):
        v.open_viewer(None, None, print, launch=never, timeout_s=0.2)


# ------------------------------------------------------------------ live stepping


@pytest.fixture(scope="module")
def policy(command_store: tuple[ArtifactStore, Artifact]) -> tuple[ArtifactStore, Artifact]:
    """A tiny GMP policy (the one tests/cli/test_train_cmd.py trains, reused)."""
    store = command_store[0]
    res = gmpctl("train", *TINY, "--json", store=store.root)
    assert res.returncode == 0, res.stderr
    return store, store.resolve(one_json(res.stdout)["ref"], "policy")


@pytest.fixture(scope="module")
def session(policy: tuple[ArtifactStore, Artifact]) -> v.ViewerSession:
    return v.ViewerSession(*policy, seed=0)


def test_a_step_moves_the_display_and_follows_the_keys(session: v.ViewerSession) -> None:
    env = session.env
    assert env.num_envs == 1 and session.dt == pytest.approx(0.02)
    assert session.data is not None and session.model is not env.scene.model
    np.testing.assert_array_equal(session.data.qpos, env.backend.qpos()[0])
    before = session.data.qpos.copy()
    session.keys.press(v.KEY_UP)
    session.keys.press(v.KEY_LEFT)
    session.step()
    assert not np.allclose(session.data.qpos, before)
    np.testing.assert_array_equal(session.data.qpos, env.backend.qpos()[0])
    np.testing.assert_array_equal(session.data.qvel, env.backend.qvel()[0])
    assert session.data.time == pytest.approx(session.steps * 0.02)
    # the display's kinematics are computed (mj_forward): its base body sits at the qpos
    base = session.data.xpos[env.base_body]
    np.testing.assert_allclose(base, session.data.qpos[env.bq : env.bq + 3], atol=1e-9)
    assert torch.allclose(env.command[0], torch.tensor([0.1, 0.0, 0.1]))
    assert int(env.to_resample[0]) > 10**8  # the training resampling never fires


def test_gmp_reference_markers_follow_the_robot(session: v.ViewerSession) -> None:
    for _ in range(3):
        session.step()
        markers = session.markers
        assert markers is not None and markers.shape == (KEYPOINTS, 3)
        assert np.isfinite(markers).all()
        base = session.env.base_pos[0].double().numpy()
        assert np.linalg.norm(markers[:, :2] - base[:2], axis=1).max() < 1.5
    assert markers is not None
    scene = mujoco.MjvScene(session.model, maxgeom=100)
    assert session.draw_markers(scene) == KEYPOINTS and scene.ngeom == KEYPOINTS
    for i in (0, KEYPOINTS - 1):
        assert scene.geoms[i].type == mujoco.mjtGeom.mjGEOM_SPHERE
        np.testing.assert_allclose(scene.geoms[i].pos, markers[i], atol=1e-5)
    assert scene.geoms[0].rgba[1] > 0.5  # green


def test_a_fall_resets_the_robot_and_keeps_the_keyboard_command(
    session: v.ViewerSession,
) -> None:
    env = session.env
    session.keys.press(v.KEY_SPACE)
    session.keys.press(v.KEY_UP)
    falls = session.falls
    qpos = env.backend.qpos()[:1].copy()
    qpos[0, env.bq + 2] = 0.2  # the base far below min_base_height
    env.backend.reset(np.array([0]), qpos, np.zeros_like(env.backend.qvel()[:1]))
    env._read()
    assert session.step() is True
    assert session.falls == falls + 1
    assert session.data.qpos[env.bq + 2] > 0.6  # back standing, shown
    assert torch.allclose(env.command[0], torch.tensor([0.1, 0.0, 0.0]))
    assert session.markers is not None and session.markers.shape == (KEYPOINTS, 3)
    assert session.step() is False


class FakeHandle:
    """What run_viewer uses of mujoco.viewer.Handle, for ``frames`` frames."""

    def __init__(self, model: Any, frames: int) -> None:
        self.user_scn = mujoco.MjvScene(model, maxgeom=100)
        self.frames, self.syncs, self.closed = frames, 0, False
        self.texts: list[Any] = []

    def is_running(self) -> bool:
        return self.syncs < self.frames

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        yield

    def set_texts(self, texts: Any) -> None:
        self.texts.append(texts)

    def sync(self) -> None:
        self.syncs += 1

    def close(self) -> None:
        self.closed = True


def test_run_viewer_paces_the_policy_until_the_window_closes(
    policy: tuple[ArtifactStore, Artifact],
) -> None:
    handles: list[FakeHandle] = []

    def launch(model: Any, data: Any, *, key_callback: Any) -> FakeHandle:
        assert isinstance(data, mujoco.MjData)
        key_callback(v.KEY_UP)  # a key pressed in the window
        key_callback(v.KEY_UP)
        handles.append(FakeHandle(model, frames=10))
        return handles[0]

    summary = v.run_viewer(*policy, seed=1, initial=(0.5, 0.0, 0.0), launch=launch)
    handle = handles[0]
    assert handle.closed and handle.syncs == 10
    assert summary["steps"] == 10 and summary["seconds"] == pytest.approx(0.2)
    assert summary["wall_seconds"] >= 0.15  # real time: 10 steps of 0.02 s
    assert summary["command"] == pytest.approx([0.7, 0.0, 0.0])
    assert handle.user_scn.ngeom == KEYPOINTS
    _font, grid, labels, values = handle.texts[-1][0:4]
    assert grid == mujoco.mjtGridPos.mjGRID_TOPLEFT
    assert "vx" in labels and "+0.7 m/s" in values
