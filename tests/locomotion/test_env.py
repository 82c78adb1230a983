"""The locomotion environment: layout, PD control, rewards, terminations, reference."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.actions import action_origin
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.reference import reference_from_artifact
from gmpctl.locomotion.reset import reset
from gmpctl.locomotion.scene import Scene, build_scene

PROFILE = load_robot_profile("unitree_g1")
QUIET = Randomization(push_velocity=0.0, obs_noise=0.0)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(PROFILE)


def make(scene: Scene, n: int = 4, reference: object = None, **task: object) -> LocomotionEnv:
    config = TaskConfig(
        guidance="gmp" if reference is not None else "none", randomization=QUIET, **task
    )
    return LocomotionEnv(
        PROFILE, config, num_envs=n, seed=0, reference=reference, scene=scene, nthread=1
    )


def test_observation_layout_matches_the_tensors(scene: Scene) -> None:
    env = make(scene)
    obs = env.get_observations()
    assert obs["policy"].shape[1] == sum(s for _, s in env.obs_layout.policy)
    assert obs["critic"].shape[1] == sum(s for _, s in env.obs_layout.critic)
    assert env.num_actions == 21 and env.dt == pytest.approx(0.02)


def test_pd_servos_apply_the_profile_gains(scene: Scene) -> None:
    env = make(scene, 2)
    target = np.tile(env.init_qpos[env.q_adr] + 0.1, (2, 1))
    env.backend.set_ctrl(target)
    env.backend.step(1)
    qpos, qvel = env.backend.qpos(), env.backend.qvel()
    kp = np.array([PROFILE.gains(n).kp for n in env.idx.joint_names])
    kd = np.array([PROFILE.gains(n).kd for n in env.idx.joint_names])
    limit = np.array([PROFILE.gains(n).torque_limit for n in env.idx.joint_names])
    # the force of the last substep was computed from the state before it: check its sign
    # and bounds, and the formula at the new state after a forward pass
    env.backend.batch.forward()
    scale = env.gain_scale.numpy()[:, None].astype(np.float64)  # domain randomisation
    assert (scale != 1.0).all()
    pd = scale * (kp * (target - qpos[:, env.q_adr]) - kd * qvel[:, env.v_adr])
    expected = np.clip(pd, -limit, limit)
    np.testing.assert_allclose(env.backend.actuator_force(), expected, rtol=1e-6, atol=1e-6)


def test_velocity_tracking_reward_peaks_at_the_command(scene: Scene) -> None:
    env = make(scene, 2)
    env.command[:] = torch.tensor([1.0, 0.0, 0.0])
    qpos = np.tile(env.init_qpos, (2, 1))
    qvel = np.zeros((2, scene.model.nv))
    qvel[0, env.bv] = 1.0  # heading 0: world x is forward
    env.backend.reset(np.arange(2), qpos, qvel)
    env._read()
    terms = env.rewards()
    assert terms["lin_vel_tracking"][0] == pytest.approx(3.0, abs=1e-4)
    assert terms["lin_vel_tracking"][1] == pytest.approx(3.0 * np.exp(-4.0), rel=1e-3)


def test_falls_terminate_and_time_outs_do_not(scene: Scene) -> None:
    env = make(scene, 2, episode_s=0.06)
    qpos = np.tile(env.init_qpos, (1, 1))
    qpos[0, env.bq + 2] = 0.2  # base on the floor
    env.backend.reset(np.array([0]), qpos, np.zeros((1, scene.model.nv)))
    env._read()
    _, reward, done, extras = env.step(torch.zeros(2, 21))
    assert done.tolist() == [True, False] and not extras["time_outs"][0]
    assert reward[0] < -3.0  # -200 termination per second, times the 0.02 s step
    dones = [env.step(torch.zeros(2, 21)) for _ in range(2)]
    assert dones[-1][2][1] and dones[-1][3]["time_outs"][1]


def test_seeded_runs_repeat_at_any_thread_count(scene: Scene) -> None:
    gen = torch.Generator().manual_seed(0)
    actions = [torch.randn(3, 21, generator=gen) * 0.2 for _ in range(10)]

    def run(threads: int) -> torch.Tensor:
        env = LocomotionEnv(
            PROFILE, TaskConfig(guidance="none"), num_envs=3, seed=5, scene=scene, nthread=threads
        )
        return torch.stack([env.step(a)[1] for a in actions])

    torch.testing.assert_close(run(1), run(2), rtol=0, atol=0)


def test_gmp_reference_steps_in_lockstep_and_is_observed(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 3)
    env = make(scene, 3, reference=ref)
    names = [name for name, _ in env.obs_layout.policy]
    assert names[-2:] == ["reference_next", "gait"]
    assert env.obs_layout.policy[-2] == ("reference_next", ref.layout.dim)
    before = ref.state.clone()
    obs, _, _, _ = env.step(torch.zeros(3, 21))
    assert not torch.allclose(ref.state, before)
    d = ref.layout.dim
    torch.testing.assert_close(obs["policy"][:, -d - 4 : -4], ref.state)
    # the gait block: the reference's next contacts and sole heights (in units of 8 cm)
    from gmpctl.locomotion.gait import reference_gait

    contact, height = reference_gait(ref.layout, ref.raw(), env.foot_key, env.sole)
    torch.testing.assert_close(obs["policy"][:, -4:-2], contact.float())
    torch.testing.assert_close(obs["policy"][:, -2:], height / 0.08)
    terms = env.rewards()
    assert {"joint_pos", "keypoint_pos"} <= set(terms)
    weight = PROFILE.rewards.guidance.joint_pos.weight
    assert ((terms["joint_pos"] > 0) & (terms["joint_pos"] <= weight)).all()
    ablated = make(scene, 3, reference=reference_from_artifact(store, command, 3), r_dof=False)
    assert "joint_pos" not in ablated.rewards()


def test_reference_action_base_targets_the_observed_reference_joints(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, 2, reference=ref, action_base="reference")
    raw = ref.raw()  # the frame the policy observes now, m_{t+1}
    q_ref = raw[:, ref.layout.slices["q"]]
    assert (q_ref - env.q_default).abs().max() > 0.05  # a reference pose, not the default
    sent: list[np.ndarray] = []
    set_ctrl = env.backend.set_ctrl
    env.backend.set_ctrl = lambda ctrl: (sent.append(ctrl.copy()), set_ctrl(ctrl))[1]  # type: ignore[method-assign]
    action = torch.zeros(2, 21)
    action[:, 3] = 1.0
    env.step(action)
    expected = q_ref.double().numpy().copy()
    expected[:, 3] += env.action_scale
    np.testing.assert_allclose(sent[0], expected, rtol=0, atol=1e-5)
    # the default base: the same action offsets the default pose
    plain = make(scene, 2, reference=reference_from_artifact(store, command, 2))
    torch.testing.assert_close(action_origin(plain), plain.q_default.expand(2, -1))
    with pytest.raises(ValueError, match="needs gmp guidance"):
        make(scene, 2, action_base="reference")


def test_action_filter_low_passes_the_pd_targets(scene: Scene) -> None:
    env = make(scene, 2, action_filter=0.5)
    sent: list[np.ndarray] = []
    set_ctrl = env.backend.set_ctrl
    env.backend.set_ctrl = lambda ctrl: (sent.append(ctrl.copy()), set_ctrl(ctrl))[1]  # type: ignore[method-assign]
    action = torch.zeros(2, 21)
    action[:, 3] = 1.0
    for a in (action, action, -action):
        env.step(a)
    # a_f: 0.5, then 0.5 + 0.25 = 0.75, then -0.5 + 0.375 = -0.125 (units of action)
    offsets = np.stack([s[:, 3] for s in sent]) - env.q_default[3].item()
    np.testing.assert_allclose(
        offsets / env.action_scale, [[0.5] * 2, [0.75] * 2, [-0.125] * 2], atol=1e-5
    )
    others = np.stack([s[:, :3] for s in sent]) - env.q_default[:3].double().numpy()
    np.testing.assert_allclose(others, 0.0, atol=1e-6)
    torch.testing.assert_close(env.actions, -action)  # penalties and observation: the raw action
    reset(env, torch.tensor([0]))
    assert env.filtered_actions[0].abs().max() == 0 and env.filtered_actions[1, 3] != 0
    for alpha in (0.0, 1.0):
        with pytest.raises(ValueError, match="action_filter"):
            TaskConfig(action_filter=alpha)


def test_randomization_off_keeps_the_nominal_model(scene: Scene) -> None:
    config = TaskConfig(guidance="none", randomization=Randomization.off())
    env = LocomotionEnv(PROFILE, config, num_envs=3, seed=0, scene=scene, nthread=1)
    assert (env.friction == 1.0).all() and (env.gain_scale == 1.0).all()
    assert (env.added_mass == 0.0).all()
    a, b = env.get_observations()["policy"], env.get_observations()["policy"]
    torch.testing.assert_close(a, b)  # no observation noise


def test_the_floor_friction_is_every_floor_contacts(scene: Scene) -> None:
    # MuJoCo takes a contact's friction from the geom of higher priority; the G1's feet
    # carry priority 1 (friction 0.6), so the floor must outrank them for the randomised
    # floor friction to reach the feet.
    import mujoco

    model = scene.model
    floor = model.geom("floor").id
    seen = []
    for mu in (0.4, 1.2):
        model.geom_friction[floor, 0] = mu
        data = mujoco.MjData(model)
        data.qpos[2] += 0.05
        for _ in range(100):
            mujoco.mj_step(model, data)
        frictions = [
            c.friction[0] for c in data.contact[: data.ncon] if floor in (c.geom1, c.geom2)
        ]
        assert len(frictions) >= 4  # the robot stands on its feet
        np.testing.assert_allclose(frictions, mu)
        seen.append(frictions)
    model.geom_friction[floor, 0] = 1.0
    assert seen[0] != seen[1]


def test_a_reference_of_another_robot_or_rate_is_refused() -> None:
    from types import SimpleNamespace

    from gmpctl.core.errors import InputError
    from gmpctl.core.features import FeatureLayout
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.config import TaskConfig
    from gmpctl.locomotion.env import LocomotionEnv

    g1 = load_robot_profile("unitree_g1")
    h1 = load_robot_profile("unitree_h1")

    def layout(profile, fps: float) -> SimpleNamespace:  # type: ignore[no-untyped-def]
        keys = tuple(profile.keypoints)
        feet = (profile.feet.left.keypoint, profile.feet.right.keypoint)
        joints = tuple(profile.joints.active)
        return SimpleNamespace(layout=FeatureLayout(joints, keys, feet, fps, profile.name))

    for ref, message in ((layout(h1, 50.0), "active joints"), (layout(g1, 30.0), "30 fps")):
        with pytest.raises(InputError, match=message):
            LocomotionEnv(g1, TaskConfig(), num_envs=1, seed=0, reference=ref, nthread=1)  # type: ignore[arg-type]


def test_gait_preview_shows_the_frames_the_reference_follows_later(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, 2, reference=ref, gait_preview=(1, 3))
    env.to_resample[:] = 10**6  # hold the commands
    assert env.obs_layout.policy[-1] == ("gait_preview", 8)
    assert ref.horizon == 3
    seen = ref.preview_raw(3).clone()
    obs = env.get_observations()
    from gmpctl.locomotion.gait import reference_gait

    contact, height = reference_gait(ref.layout, seen, env.foot_key, env.sole)
    torch.testing.assert_close(
        obs["policy"][:, -4:], torch.cat([contact.float(), height / 0.08], 1)
    )
    for _ in range(3):
        _, _, done, _ = env.step(torch.zeros(2, 21))
        assert not done.any()
    # no re-anchoring in three steps of a standing robot at 3 rad: the frame followed now
    # is the one previewed three steps ago
    torch.testing.assert_close(ref.raw(), seen)
    # an anchored reference regenerates its preview from the new frame
    ids = torch.tensor([0])
    ref.anchor(ids, env.features()[ids])
    ref.advance_some(ids, env.command[ids])
    assert not torch.allclose(ref.preview_raw(3)[0], seen[0])


def test_stand_reference_follows_the_prior_from_the_standing_frame_under_a_stop(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, 2, reference=ref, stand_reference=True)
    s = ref.layout.slices
    frame = env.stand_frame
    assert frame is not None
    # the standing frame: the default pose at rest, upright, at the keyframe's height
    torch.testing.assert_close(frame[s["q"]], env.q_default)
    assert float(frame[0]) == pytest.approx(float(env.init_qpos[env.bq + 2]))
    assert float(frame[1:9].abs().max()) < 1e-6  # roll, pitch, base velocities
    feet = frame[s["p_key"]].view(-1, 3)[list(env.foot_key), 2] + frame[0] - env.sole
    assert float(feet.abs().max()) < 0.02  # soles on the floor
    env.to_resample[:] = 10**6  # hold the commands: 0 stands, 1 walks
    env.command[:] = torch.tensor([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    for _ in range(3):
        env.step(torch.zeros(2, 21))
    # the standing environment's frame is the prior's next frame from the standing frame
    stand = ref.normalise(frame[None])
    expected = ref.denormalise(ref._next(torch.zeros(1, 3), stand))
    torch.testing.assert_close(ref.raw()[:1], expected)
    assert not torch.allclose(ref.raw()[1:], expected, atol=1e-3)  # the walker's rolls on
    # without the option the stop keeps the prior's own reference
    plain = make(scene, 2, reference=reference_from_artifact(store, command, 2))
    plain.to_resample[:] = 10**6
    plain.command[:] = env.command
    for _ in range(3):
        plain.step(torch.zeros(2, 21))
    assert not torch.allclose(plain.reference.raw()[:1], expected, atol=1e-3)

    # held with a preview: the preview generated once equals the one an anchor regenerates
    assert plain.stand_frame is None  # computed only for the option
    held = make(
        scene,
        2,
        reference=reference_from_artifact(store, command, 2),
        gait_preview=(1, 3),
        stand_reference=True,
    )
    gen, ids = held.reference, torch.tensor([0])
    assert gen is not None and held.stand_frame is not None
    gen.hold(ids, held.stand_frame)
    gen.hold(torch.tensor([1]), held.stand_frame)  # the second one from the cache
    assert not gen.stale.any()
    after_hold = gen.advance_some(torch.arange(2), torch.zeros(2, 3))
    preview = gen.ahead.clone()
    gen.anchor(torch.arange(2), held.stand_frame.expand(2, -1))
    torch.testing.assert_close(gen.advance_some(torch.arange(2), torch.zeros(2, 3)), after_hold)
    torch.testing.assert_close(gen.ahead, preview)
    torch.testing.assert_close(after_hold[0], after_hold[1])


def test_gait_preview_of_the_clock_is_the_clock_later_and_mirrors(scene: Scene) -> None:
    env = LocomotionEnv(
        PROFILE,
        TaskConfig(guidance="clock", randomization=QUIET, gait_preview=(10,)),
        num_envs=2,
        seed=0,
        scene=scene,
        nthread=1,
    )
    env.command[:] = torch.tensor([0.5, 0.0, 0.0])
    from gmpctl.locomotion.gait import clock_gait
    from gmpctl.locomotion.symmetry import observation_mirror

    contact, height = clock_gait((env.episode_length_buf + 11).float() * env.dt, env._moving())
    preview = env.get_observations()["policy"][:, -4:]
    torch.testing.assert_close(preview, torch.cat([contact.float(), height / 0.08], 1))
    mirrored = observation_mirror(env)["policy"](env.get_observations()["policy"])[:, -4:]
    torch.testing.assert_close(mirrored, preview[:, [1, 0, 3, 2]])


def test_gait_preview_needs_a_gait_source_and_valid_frames(scene: Scene) -> None:
    with pytest.raises(ValueError, match="needs a gait source"):
        make(scene, 1, gait_preview=(5,))
    with pytest.raises(ValueError, match="increasing frame counts"):
        TaskConfig(gait_preview=(10, 5))


def test_gait_phase_shows_the_reference_phase_where_the_clock_shows_its_own(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, 2, reference=ref, gait_phase=True, gait_preview=(4, 8))
    env.to_resample[:] = 10**6
    names = [name for name, _ in env.obs_layout.policy]
    assert names[-3:] == ["gait", "clock_phase", "gait_preview"]
    from gmpctl.locomotion.gait import reference_gait
    from gmpctl.locomotion.observations import reference_phase

    start = env.gait_phase.elapsed.clone()  # type: ignore[union-attr]
    for _ in range(5):
        env.step(torch.zeros(2, 21))
    tracker = env.gait_phase
    assert tracker is not None
    contact, _ = reference_gait(ref.layout, ref.raw(), env.foot_key, env.sole)
    assert torch.equal(tracker.stance, contact[:, 0])  # the frame the robot follows next
    assert (tracker.elapsed <= start + 5).all()
    angle = 2 * torch.pi * reference_phase(env)
    at = sum(size for name, size in env.obs_layout.policy[: names.index("clock_phase")])
    torch.testing.assert_close(
        env.get_observations()["policy"][:, at : at + 2],
        torch.stack((torch.sin(angle), torch.cos(angle)), 1),
    )
    with pytest.raises(ValueError, match="gait_phase needs the GMP reference"):
        TaskConfig(guidance="clock", gait_phase=True)


def test_smoothed_gait_phase_moves_once_a_step_however_often_it_is_observed(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, 2, reference=ref, gait_phase=True, gait_phase_smooth=True, gait_preview=(4,))
    env.to_resample[:] = 10**6
    names = [name for name, _ in env.obs_layout.policy]
    at = sum(size for name, size in env.obs_layout.policy[: names.index("clock_phase")])
    tracker = env.gait_phase
    assert tracker is not None and tracker.smooth
    seen = []
    for _ in range(6):
        env.step(torch.zeros(2, 21))
        first = env.get_observations()["policy"][:, at : at + 2]
        torch.testing.assert_close(env.get_observations()["policy"][:, at : at + 2], first)
        angle = 2 * torch.pi * tracker.value
        torch.testing.assert_close(first, torch.stack((torch.sin(angle), torch.cos(angle)), 1))
        seen.append(tracker.value.clone())
    step = torch.remainder(torch.stack(seen).diff(dim=0) + 0.5, 1.0) - 0.5
    assert (step >= 0).all() and (step < 0.1).all() and (step > 0).any()
