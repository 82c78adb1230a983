"""PPO training of the policy: seeded, exactly resumable, exported networks equal the actor."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.export import export_policy
from gmpctl.locomotion.scene import Scene, build_scene
from gmpctl.locomotion.train import PPOSettings, chunk_iterations, make_runner, train_policy

PROFILE = load_robot_profile("unitree_g1")
TINY = PPOSettings(
    num_envs=8, steps_per_env=6, max_iterations=4, checkpoint_every=2, hidden=(32, 32)
)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(PROFILE)


def env(scene: Scene) -> LocomotionEnv:
    task = TaskConfig(guidance="none", randomization=Randomization(obs_noise=0.0))
    return LocomotionEnv(PROFILE, task, num_envs=8, seed=0, scene=scene, nthread=1)


def weights(runner: object) -> torch.Tensor:
    actor = runner.alg.get_policy()  # type: ignore[attr-defined]
    return torch.cat([p.detach().flatten() for p in actor.parameters()])


def test_training_is_seeded_and_resume_continues(scene: Scene, tmp_path: Path) -> None:
    def run(folder: str, iterations: int, resume: bool = False) -> tuple[object, list]:
        d = tmp_path / folder
        d.mkdir(exist_ok=True)
        cfg = TINY.model_copy(update={"max_iterations": iterations})
        runner, hist, _ = train_policy(env(scene), cfg, seed=0, run_dir=d, resume=resume)
        return runner, hist

    a, hist = run("a", 4)
    b, _ = run("b", 4)
    torch.testing.assert_close(weights(a), weights(b))
    torch.manual_seed(0)
    initial = make_runner(env(scene), TINY, None, "cpu")
    assert not torch.allclose(weights(initial), weights(a))  # PPO changed the policy
    assert [h["iteration"] for h in hist] == [2.0, 4.0]
    assert {"episode_length_s", "reward.lin_vel_tracking", "steps_per_s"} <= set(hist[-1])
    run("c", 2)
    resumed, hist_c = run("c", 4, resume=True)
    assert [h["iteration"] for h in hist_c] == [2.0, 4.0]  # continued, not restarted
    assert resumed.current_learning_iteration >= 2  # type: ignore[attr-defined]


def test_exports_reproduce_the_actor(scene: Scene, tmp_path: Path) -> None:
    import onnx

    e = env(scene)
    runner, _, _ = train_policy(
        e, TINY.model_copy(update={"max_iterations": 1}), seed=0, run_dir=tmp_path, resume=False
    )
    out = tmp_path / "export"
    out.mkdir()
    export_policy(runner, e, lambda name: out / name, None)
    obs = e.get_observations()
    expected = runner.alg.get_policy()(obs)
    jit = torch.jit.load(str(out / "policy.pt"))
    torch.testing.assert_close(jit(obs["policy"]), expected, rtol=1e-5, atol=1e-5)
    exported = torch.export.load(str(out / "policy.pt2")).module()
    torch.testing.assert_close(exported(obs["policy"]), expected, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(exported(obs["policy"][:1]), expected[:1], rtol=1e-5, atol=1e-5)
    onnx.checker.check_model(onnx.load(str(out / "policy.onnx")))
    meta = json.loads((out / "policy.json").read_text())
    assert meta["joint_names"] == list(e.idx.joint_names) and meta["control_rate_hz"] == 50.0
    assert sum(s for _, s in meta["observation_layout"]["policy"]) == obs["policy"].shape[1]
    assert meta["pd_gains"]["left_knee_joint"]["kp"] == PROFILE.gains("left_knee_joint").kp


def test_symmetry_augmentation_trains_on_mirrored_batches(
    scene: Scene, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gmpctl.locomotion.symmetry import augment
    from gmpctl.locomotion.train import runner_config

    cfg = TINY.model_copy(update={"max_iterations": 2, "symmetry": True})
    sym = runner_config(cfg)["algorithm"]["symmetry_cfg"]
    assert sym["data_augmentation_func"] is augment and sym["use_data_augmentation"] is True
    assert "symmetry_cfg" not in runner_config(TINY)["algorithm"]
    seen: list[int] = []
    e = env(scene)
    original = augment

    def counting(env: object, obs: object = None, actions: object = None) -> object:
        out = original(env, obs, actions)  # type: ignore[arg-type]
        if out[0] is not None:
            seen.append(int(out[0].batch_size[0]))
        return out

    import gmpctl.locomotion.symmetry as symmetry

    monkeypatch.setattr(symmetry, "augment", counting)
    d = tmp_path / "sym"
    d.mkdir()
    _, hist, _ = train_policy(e, cfg, seed=0, run_dir=d, resume=False)
    # every mini-batch (8 envs x 6 steps / 4 mini-batches = 12) doubled by its mirror
    assert seen and set(seen) == {24}
    assert hist[-1]["iteration"] == 2.0


def _asymmetry(runner: object, e: LocomotionEnv) -> float:
    """Mean squared gap between the policy's action on mirrored observations and its
    mirrored action on the originals, on the environment's current observations."""
    from gmpctl.locomotion.symmetry import augment

    policy = runner.alg.get_policy()  # type: ignore[attr-defined]
    obs, _ = augment(e, e.get_observations())
    assert obs is not None
    with torch.no_grad():
        act = policy(obs)
        n = act.shape[0] // 2
        _, mirrored = augment(e, actions=act[:n])
    assert mirrored is not None
    return float(((act[n:] - mirrored[n:]) ** 2).mean())


def test_mirror_loss_makes_the_policy_symmetric(scene: Scene, tmp_path: Path) -> None:
    from gmpctl.locomotion.train import runner_config

    cfg = TINY.model_copy(update={"max_iterations": 2, "mirror_loss": 50.0})
    sym = runner_config(cfg)["algorithm"]["symmetry_cfg"]
    assert sym["use_mirror_loss"] is True and sym["mirror_loss_coeff"] == 50.0
    assert sym["use_data_augmentation"] is False  # the loss alone, no doubled batches
    gaps = []
    for name, c in (("off", TINY.model_copy(update={"max_iterations": 2})), ("on", cfg)):
        d = tmp_path / name
        d.mkdir()
        e = env(scene)
        runner, _, _ = train_policy(e, c, seed=0, run_dir=d, resume=False)
        gaps.append(_asymmetry(runner, e))
    assert gaps[1] < 0.5 * gaps[0], gaps


def test_the_last_chunk_is_cut_to_the_minutes_left() -> None:
    assert chunk_iterations(25, 1000.0, None) == 25  # the first chunk is not timed yet
    assert chunk_iterations(25, 1000.0, 7.0) == 25  # 142 would fit
    assert chunk_iterations(25, 70.0, 7.0) == 10
    assert chunk_iterations(25, 3.0, 7.0) == 1  # at least one iteration
    assert chunk_iterations(4, 70.0, 7.0) == 4  # never more than asked
