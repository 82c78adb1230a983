"""The reference time-warped to the robot's steps: the generator's skips and holds, and
which of them each constructed robot / reference contact pattern asks for."""

from __future__ import annotations

import pytest
import torch

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.reference import reference_from_artifact
from gmpctl.locomotion.reference_warp import warp_steps
from gmpctl.locomotion.scene import Scene, build_scene

PROFILE = load_robot_profile("unitree_g1")
J = len(PROFILE.joints.active)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(PROFILE)


def _env(scene: Scene, command_store: tuple[ArtifactStore, Artifact], n: int) -> LocomotionEnv:
    store, command = command_store
    ref = reference_from_artifact(store, command, n)
    config = TaskConfig(
        randomization=Randomization.off(), guidance="gmp", gait_preview=(4,), reference_warp=True
    )
    return LocomotionEnv(PROFILE, config, num_envs=n, seed=0, reference=ref, scene=scene, nthread=1)


def test_advance_by_holds_steps_or_skips_through_the_preview(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    env = _env(scene, command_store, 3)
    env.step(torch.zeros(3, J))
    ref = env.reference
    assert ref is not None and ref.horizon == 4 and not ref.stale.any()
    state, ahead = ref.state.clone(), ref.ahead.clone()
    ref.advance_by(torch.arange(3), torch.tensor([0, 1, 3]), env.command)
    torch.testing.assert_close(ref.state[0], state[0])  # held
    torch.testing.assert_close(ref.ahead[0], ahead[0])
    torch.testing.assert_close(ref.state[1], ahead[1, 0])  # one frame on
    torch.testing.assert_close(ref.ahead[1, :3], ahead[1, 1:])
    torch.testing.assert_close(ref.state[2], ahead[2, 2])  # skipped to the third frame ahead
    torch.testing.assert_close(ref.ahead[2, :1], ahead[2, 3:])
    # the preview is extended by the prior from its last frame
    expected = ref.model.decode(ref.encoder(env.command[2:], ahead[2:, -1]), ahead[2:, -1])
    torch.testing.assert_close(ref.ahead[2, 1], expected[0], rtol=1e-5, atol=1e-5)


def test_warp_skips_to_the_reference_landing_and_holds_for_the_robots(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact], monkeypatch: pytest.MonkeyPatch
) -> None:
    env = _env(scene, command_store, 4)
    env.step(torch.zeros(4, J))
    t, f = True, False
    now = torch.tensor([[f, t], [f, t], [t, t], [f, t]])  # the reference's feet now
    future = torch.zeros(4, 4, 2, dtype=torch.bool)
    future[0, 2:, 0] = True  # env 0: the left foot lands 3 frames ahead
    future[1, :, 0] = True  # env 1: it lands at the next frame
    future[3, :, 0] = True  # env 3: likewise
    future[..., 1] = True

    def targets(raw: torch.Tensor, ahead: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        c = now if raw.shape[0] == 4 else future.reshape(16, 2)
        return c, torch.zeros(c.shape)

    monkeypatch.setattr(env, "gait_targets", targets)
    env.touchdown[:] = torch.tensor([[t, f], [f, f], [f, f], [f, f]])  # env 0's robot landed
    env.seen_contact[:] = True
    env.last_filtered_contact[:] = torch.tensor([[t, t], [f, t], [t, t], [f, t]])  # 1, 3: up
    env.warp_held[:] = torch.tensor([0, 0, 0, 10])  # env 3 has waited 0.2 s: no longer
    live, fresh = torch.arange(4), torch.zeros(4, dtype=torch.bool)
    assert warp_steps(env, live, fresh).tolist() == [3, 0, 1, 1]
    assert env.warp_held.tolist() == [0, 1, 0, 0]
    # a reference anchored this step has no preview yet: one frame
    assert warp_steps(env, live, torch.ones(4, dtype=torch.bool)).tolist() == [1, 1, 1, 1]


def test_warp_needs_the_reference_gait_and_its_preview() -> None:
    with pytest.raises(ValueError, match="reference_warp needs"):
        TaskConfig(guidance="gmp", reference_warp=True)
    with pytest.raises(ValueError, match="reference_warp needs"):
        TaskConfig(guidance="clock", reference_warp=True, gait_preview=(4,))
