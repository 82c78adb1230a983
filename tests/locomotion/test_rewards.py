"""Every reward term against a value computed by hand on a constructed state, weights
from the profile, the positive-reward clip, and the reference across resets."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from gmpctl.core.robot_profile import RobotProfile, load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.reference import reference_from_artifact
from gmpctl.locomotion.rewards import (
    average_velocity,
    heading_velocity,
    tracking_log,
    update_contacts,
)
from gmpctl.locomotion.scene import Scene, build_scene

PROFILE = load_robot_profile("unitree_g1")
J = len(PROFILE.joints.active)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(PROFILE)


def make(
    scene: Scene, profile: RobotProfile = PROFILE, reference: object = None, **task: object
) -> LocomotionEnv:
    task.setdefault("guidance", "gmp" if reference is not None else "none")
    task.setdefault("penalty_ramp_steps", 0)  # full weights unless a test ramps them
    config = TaskConfig(randomization=Randomization.off(), **task)  # type: ignore[arg-type]
    return LocomotionEnv(
        profile, config, num_envs=2, seed=0, reference=reference, scene=scene, nthread=1
    )


def place(env: LocomotionEnv, qpos: np.ndarray, qvel: np.ndarray) -> None:
    """Put both environments in the given state and read it."""
    env.backend.reset(np.arange(2), qpos, qvel)
    env._read()


def standing(env: LocomotionEnv) -> tuple[np.ndarray, np.ndarray]:
    return np.tile(env.init_qpos, (2, 1)), np.zeros((2, env.scene.model.nv))


def test_base_motion_penalties(scene: Scene) -> None:
    env = make(scene)
    qpos, qvel = standing(env)
    roll = 0.3
    qpos[1, env.bq + 3 : env.bq + 7] = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
    qvel[1, env.bv + 2] = 0.5  # vertical velocity, m/s
    qvel[1, env.bv + 3 : env.bv + 5] = [0.3, 0.4]  # roll and pitch rates, body frame
    place(env, qpos, qvel)
    t = env.rewards()
    assert t["orientation"][0] == pytest.approx(0.0, abs=1e-6)
    assert t["orientation"][1] == pytest.approx(-6.0 * math.sin(roll) ** 2, rel=1e-4)
    assert t["lin_vel_z"][1] == pytest.approx(-0.8 * 0.25, rel=1e-4)
    assert t["ang_vel_xy"][1] == pytest.approx(-0.05 * 0.25, rel=1e-4)


def test_joint_and_action_penalties(scene: Scene) -> None:
    env = make(scene)
    qpos, qvel = standing(env)
    qpos[1, env.q_adr] += 0.1
    qvel[1, env.v_adr] = 1.0
    place(env, qpos, qvel)
    env.last_dof_vel = torch.zeros(2, J)
    env.actions = torch.full((2, J), 0.5)
    env.last_actions = torch.full((2, J), 0.2)
    env.last_last_actions = torch.full((2, J), -0.3)
    t = env.rewards()
    assert t["dof_deviation"][1] == pytest.approx(-0.1 * 0.1**2 * J, rel=1e-3)  # squared
    assert t["dof_vel"][1] == pytest.approx(-5e-4 * J, rel=1e-4)
    assert t["dof_acc"][1] == pytest.approx(-2e-8 * J * (1.0 / 0.02) ** 2, rel=1e-4)
    assert t["action_rate"][0] == pytest.approx(-0.01 * J * 0.3**2, rel=1e-4)
    assert t["action_smoothness"][0] == pytest.approx(-5e-3 * J * 0.2**2, rel=1e-3)


def test_feet_air_time_and_no_fly(scene: Scene) -> None:
    env = make(scene)
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    env.air_time = torch.tensor([[0.7, 0.0], [0.3, 0.0]])
    env.seen_contact = torch.ones(2, 2, dtype=torch.bool)
    env.last_contact = torch.zeros(2, 2, dtype=torch.bool)
    env.contact = torch.ones(2, 2, dtype=torch.bool)
    t = env.rewards()
    # G1 profile: min(T_air, cap 0.4) - target 0.1, weight 20
    assert t["feet_air_time"][0] == pytest.approx(20.0 * (0.4 - 0.1), rel=1e-5)
    assert t["feet_air_time"][1] == 0.0  # standing command: no stepping reward
    # support: single support pays while moving, double support while standing
    assert t["no_fly"].tolist() == pytest.approx([0.0, 0.8])
    env.contact = torch.tensor([[True, False], [True, False]])
    t = env.rewards()
    assert t["no_fly"].tolist() == pytest.approx([0.8, 0.0])
    env.contact = torch.zeros(2, 2, dtype=torch.bool)
    t = env.rewards()
    assert t["no_fly"].tolist() == [0.0, 0.0] and t["feet_air_time"].tolist() == [0.0, 0.0]


def test_feet_force_above_the_limit(scene: Scene) -> None:
    reg = PROFILE.rewards.regularization.model_copy(
        update={
            "feet_force": PROFILE.rewards.regularization.feet_force.model_copy(
                update={"weight": -0.01}
            )
        }
    )
    rewards = PROFILE.rewards.model_copy(update={"regularization": reg})
    env = make(scene, PROFILE.model_copy(update={"rewards": rewards}))
    place(env, *standing(env))
    weight = float(scene.model.body_mass.sum()) * 9.81
    limit = 1.5 * weight  # the profile's feet_force_limit, body weights
    env.foot_force = torch.zeros(2, 2, 3)
    env.foot_force[0, 0, 0] = limit + 200.0  # a landing 200 N above the limit
    env.foot_force[0, 1, 0] = limit - 50.0  # below it: free
    env.foot_force[1, :, 0] = 0.5 * weight  # standing on both feet
    t = env.rewards()
    assert t["feet_force"][0] == pytest.approx(-0.01 * 200.0, rel=1e-4)
    assert t["feet_force"][1] == 0.0
    # a penalty: the penalty curriculum scales it
    env.config = env.config.model_copy(update={"penalty_ramp_steps": 10**9})
    assert env.penalty_scale() < 1.0
    assert env.rewards()["feet_force"][0] == pytest.approx(-2.0 * env.penalty_scale(), rel=1e-4)


def test_feet_air_time_negative_part(scene: Scene) -> None:
    rewards = PROFILE.rewards.model_copy(
        update={"feet_air_time_negative": True, "feet_air_time_target": 0.3}
    )
    env = make(scene, PROFILE.model_copy(update={"rewards": rewards}))
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.seen_contact = torch.ones(2, 2, dtype=torch.bool)
    env.last_contact = torch.zeros(2, 2, dtype=torch.bool)
    env.contact = torch.tensor([[True, False], [True, True]])
    # env 0: a 0.1 s tap of the left foot costs 20 * (0.1 - 0.3); env 1: a 0.7 s swing
    # (capped at 0.4) pays 20 * (0.4 - 0.3) and a 0.3 s one nothing
    env.air_time = torch.tensor([[0.1, 0.05], [0.7, 0.3]])
    t = env.rewards()
    assert t["feet_air_time"][0] == pytest.approx(20.0 * (0.1 - 0.3), rel=1e-5)
    assert t["feet_air_time"][1] == pytest.approx(20.0 * (0.4 - 0.3), rel=1e-5)
    env.command[0] = 0.0  # standing command: a touchdown neither pays nor costs
    assert env.rewards()["feet_air_time"][0] == 0.0
    # a foot that stood on the floor at the last step too is no touchdown: its air time is
    # this step's dt (the env adds it before the rewards), and it costs nothing
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.air_time = torch.full((2, 2), env.dt)
    env.last_filtered_contact = torch.ones(2, 2, dtype=torch.bool)
    env.contact = torch.ones(2, 2, dtype=torch.bool)
    assert env.rewards()["feet_air_time"].tolist() == [0.0, 0.0]


def test_feet_air_time_unfiltered_counts_a_one_step_bounce(scene: Scene) -> None:
    rewards = PROFILE.rewards.model_copy(
        update={
            "feet_air_time_negative": True,
            "feet_air_time_unfiltered": True,
            "feet_air_time_target": 0.3,
        }
    )
    env = make(scene, PROFILE.model_copy(update={"rewards": rewards}))
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.seen_contact = torch.ones(2, 2, dtype=torch.bool)
    env.last_filtered_contact = torch.ones(2, 2, dtype=torch.bool)  # the filter saw no break
    env.contact = torch.ones(2, 2, dtype=torch.bool)
    # env 0: the left foot was off the floor at the last step only (a bounce: 2 steps of
    # air time with this one's); env 1: both feet stood
    env.last_contact = torch.tensor([[False, True], [True, True]])
    env.air_time = torch.tensor([[0.04, 0.02], [0.02, 0.02]])
    t = env.rewards()
    assert t["feet_air_time"][0] == pytest.approx(20.0 * (0.04 - 0.3), rel=1e-5)
    assert t["feet_air_time"][1] == 0.0


def _with_weights(**weights: float) -> RobotProfile:
    reg = PROFILE.rewards.regularization
    reg = reg.model_copy(
        update={k: getattr(reg, k).model_copy(update={"weight": w}) for k, w in weights.items()}
    )
    return PROFILE.model_copy(
        update={"rewards": PROFILE.rewards.model_copy(update={"regularization": reg})}
    )


def test_flight_and_feet_bounce_on_raw_contacts(scene: Scene) -> None:
    assert "flight" not in make(scene).rewards()  # weight 0 in the shipped profile: no term
    env = make(scene, _with_weights(flight=-30.0, feet_bounce=-20.0))
    place(env, *standing(env))
    env.command[:] = 0.0  # both count whatever the command
    env.seen_contact = torch.ones(2, 2, dtype=torch.bool)
    # env 0: neither foot on the floor now (a hop), though the filter still sees contact;
    # env 1: the left foot is back after one step off (a bounce), the right after 0.1 s
    # off (a swing, no bounce)
    env.contact = torch.tensor([[False, False], [True, True]])
    env.last_contact = torch.tensor([[True, True], [False, False]])
    env.raw_air_time = torch.tensor([[0.0, 0.0], [0.02, 0.1]])
    t = env.rewards()
    assert t["flight"].tolist() == [-30.0, 0.0]
    assert t["feet_bounce"].tolist() == [0.0, -20.0]
    # two steps off is a bounce too (feet_bounce_air 0.04 s); no flight before both feet
    env.raw_air_time = torch.tensor([[0.0, 0.0], [0.04, 0.04]])
    env.seen_contact = torch.tensor([[False, True], [True, True]])
    t = env.rewards()
    assert t["flight"].tolist() == [0.0, 0.0]
    assert t["feet_bounce"].tolist() == [0.0, -40.0]


def test_feet_slip_on_raw_contacts(scene: Scene) -> None:
    assert "feet_slip" not in make(scene).rewards()  # weight 0 in the shipped profile
    env = make(scene, _with_weights(feet_slip=-3.0))
    place(env, *standing(env))
    left, right = env.foot_key
    env.prev_keypoints = env.keypoints.clone()
    # env 0: the left foot slid 6 mm forward and 8 mm sideways in the 20 ms step (0.5 m/s),
    # on the floor; the right foot rose 1 cm (vertical motion is not a slip)
    # env 1: the same motions with the left foot off the floor (a swing, no slip)
    env.prev_keypoints[:, left, :2] -= torch.tensor([0.3, 0.4]) * env.dt
    env.prev_keypoints[:, right, 2] -= 0.01
    env.contact = torch.tensor([[True, True], [False, True]])
    t = env.rewards()
    assert t["feet_slip"][0] == pytest.approx(-3.0 * 0.25, rel=1e-4)
    assert t["feet_slip"][1] == pytest.approx(0.0, abs=1e-6)


def test_single_stance_pays_a_swing_by_its_length_and_a_tap_nothing(scene: Scene) -> None:
    assert "single_stance" not in make(scene).rewards()  # weight 0 in the shipped profile
    env = make(scene, _with_weights(single_stance=5.0))
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.seen_contact[:] = True
    env.last_contact[:] = True
    env.air_time = torch.zeros(2, 2)
    env.contact_time = torch.full((2, 2), 0.5)  # both feet on the floor for 0.5 s
    # env 0: the left foot swings for three steps; env 1: it taps (one step off)
    raw = [
        [[False, True], [False, True]],
        [[False, True], [True, True]],
        [[False, True], [True, True]],
        [[True, True], [True, True]],
    ]
    paid = []
    for contact in raw:
        env.air_time += env.dt * env.seen_contact  # as LocomotionEnv.step does
        env.contact = torch.tensor(contact)
        paid.append(env.rewards()["single_stance"].tolist())
        update_contacts(env)
    dt = env.dt
    # the first step off is hidden by the contact filter (double support), then single
    # support: the swing foot's 1 and 2 steps in the air against the stance foot's 0.54
    # and 0.56 s on the floor
    expected = [[0.0, 0.0], [5.0 * dt, 0.0], [5.0 * 2 * dt, 0.0], [0.0, 0.0]]
    assert paid == [pytest.approx(row, abs=1e-6) for row in expected]
    # capped at feet_air_time_cap (0.4 s); nothing while commanded to stand
    env.contact = torch.tensor([[False, True], [False, True]])
    env.last_contact = env.contact.clone()
    env.air_time = torch.tensor([[0.7, 0.0], [0.7, 0.0]])
    env.contact_time = torch.tensor([[0.0, 0.9], [0.0, 0.9]])
    env.command[1] = 0.0
    t = env.rewards()["single_stance"]
    assert t.tolist() == pytest.approx([5.0 * 0.4, 0.0])


def test_raw_air_time_counts_the_steps_off_the_floor(scene: Scene) -> None:
    env = make(scene)
    place(env, *standing(env))
    env.raw_air_time = torch.zeros(2, 2)
    for contact in ([False, True], [False, True], [True, True]):
        # at this step's reward, raw_air_time is the time off up to the last step
        seen = env.raw_air_time.clone()
        env.contact = torch.tensor([contact, [True, True]])
        update_contacts(env)
    assert seen[0].tolist() == pytest.approx([2 * env.dt, 0.0])
    assert env.raw_air_time.tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_air_time_contact_filter_and_spurious_touchdowns(scene: Scene) -> None:
    env = make(scene)
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.air_time = torch.tensor([[0.02, 0.0], [0.3, 0.0]])
    env.last_contact = torch.zeros(2, 2, dtype=torch.bool)
    env.contact = torch.tensor([[True, True], [True, True]])
    # env 0: a short flicker after a real contact earns nothing (no negative part); env 1:
    # a foot never seen on the floor since the reset (it started 1 mm up) earns nothing
    env.seen_contact = torch.tensor([[True, True], [False, False]])
    t = env.rewards()
    assert t["feet_air_time"][0] == 0.0
    assert t["feet_air_time"][1] == 0.0
    env.air_time = torch.tensor([[0.3, 0.0], [0.3, 0.0]])
    t = env.rewards()
    assert t["feet_air_time"][0] == pytest.approx(20.0 * (0.3 - 0.1), rel=1e-5)
    assert t["feet_air_time"][1] == 0.0
    # a contact lost for one step still counts as contact (filter: now or last step)
    env.contact = torch.zeros(2, 2, dtype=torch.bool)
    env.last_contact = torch.tensor([[True, False], [True, False]])
    assert env.rewards()["no_fly"].tolist() == pytest.approx([0.8, 0.8])


def test_angular_velocity_tracking(scene: Scene) -> None:
    env = make(scene)
    qpos, qvel = standing(env)
    qvel[:, env.bv + 5] = 0.3  # yaw rate (body z = world z upright)
    place(env, qpos, qvel)
    env.command[:] = torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, -0.2]])
    t = env.rewards()
    assert t["ang_vel_tracking"][0] == pytest.approx(2.5, rel=1e-4)
    assert t["ang_vel_tracking"][1] == pytest.approx(2.5 * math.exp(-4 * 0.25), rel=1e-3)


def test_weights_come_from_the_profile(scene: Scene) -> None:
    reg = PROFILE.rewards.regularization
    doubled = reg.model_copy(
        update={"orientation": reg.orientation.model_copy(update={"weight": -12.0})}
    )
    rewards = PROFILE.rewards.model_copy(update={"regularization": doubled})
    env = make(scene, PROFILE.model_copy(update={"rewards": rewards}))
    qpos, qvel = standing(env)
    qpos[:, env.bq + 3 : env.bq + 7] = [math.cos(0.15), math.sin(0.15), 0.0, 0.0]
    place(env, qpos, qvel)
    assert env.rewards()["orientation"][0] == pytest.approx(-12.0 * math.sin(0.3) ** 2, rel=1e-4)


def test_summed_reward_is_clipped_at_zero_before_the_termination(scene: Scene) -> None:
    def first_reward(clip: bool) -> torch.Tensor:
        env = make(scene, only_positive_rewards=clip)
        qpos, qvel = standing(env)
        qpos[0, env.bq + 2] = 0.2  # env 0 on the floor: a fall
        qvel[:, env.v_adr] = 8.0  # heavy joint-velocity penalties for both
        place(env, qpos, qvel)
        return env.step(torch.full((2, J), 3.0))[1]

    clipped, raw = first_reward(True), first_reward(False)
    assert raw[1] < 0 and clipped[1] == 0.0
    assert clipped[0] == pytest.approx(-200 * 0.02, rel=1e-6)  # only the termination
    assert raw[0] < clipped[0]


def test_guidance_terms_follow_the_reference(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref)
    place(env, *standing(env))
    feats = env.features()
    q = ref.layout.slices["q"]
    shifted = feats.clone()
    shifted[1, q.start] += 0.5  # env 1's reference: one joint 0.5 rad away
    ref.anchor(torch.arange(2), shifted)
    t = env.rewards()
    w = PROFILE.rewards.guidance
    assert t["joint_pos"][0] == pytest.approx(w.joint_pos.weight, rel=1e-4)
    assert t["joint_pos"][1] == pytest.approx(w.joint_pos.weight * math.exp(-0.7 * 0.5), rel=1e-3)
    assert t["keypoint_pos"][0] == pytest.approx(w.keypoint_pos.weight, rel=1e-3)


def test_guidance_joint_scale_weighs_each_joints_error(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    first = PROFILE.joints.active[0]
    guid = PROFILE.rewards.guidance.model_copy(update={"joint_scale": {first: 2.0}})
    profile = PROFILE.model_copy(
        update={"rewards": PROFILE.rewards.model_copy(update={"guidance": guid})}
    )
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, profile, reference=ref)
    assert list(env.idx.joint_names) == list(PROFILE.joints.active)
    place(env, *standing(env))
    shifted = env.features().clone()
    q = ref.layout.slices["q"]
    shifted[0, q.start] += 0.5  # env 0: the scaled joint 0.5 rad away, err 2 * 0.5
    shifted[1, q.start + 1] += 0.5  # env 1: an unscaled joint 0.5 rad away
    ref.anchor(torch.arange(2), shifted)
    t = env.rewards()
    w = guid.joint_pos.weight
    assert t["joint_pos"][0] == pytest.approx(w * math.exp(-0.7 * 1.0), rel=1e-3)
    assert t["joint_pos"][1] == pytest.approx(w * math.exp(-0.7 * 0.5), rel=1e-3)


def test_reference_is_re_anchored_to_the_robot_at_a_reset(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref)
    for _ in range(3):
        env.step(torch.zeros(2, J))
    kept = ref.state[1].clone()
    env.reset_envs(torch.tensor([0]))
    # env 0 restarts from one prior step after its own new state; env 1 is untouched
    start = ref.normalise(env.features()[:1])
    expected = ref.model.decode(ref.encoder(env.command[:1], start), start)
    torch.testing.assert_close(ref.state[:1], expected, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(ref.state[1], kept)
    torch.testing.assert_close(env.ref_next[0], ref.state[0])


@pytest.mark.parametrize("anchor", ["continuous", "reset", "drift", "interval"])
def test_reference_follows_the_anchor_mode_between_resets(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact], anchor: str
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref, anchor=anchor)
    env.step(torch.zeros(2, J))
    before = ref.state.clone()
    keypoints = env.keypoints.clone()
    env.step(torch.zeros(2, J))
    if anchor == "continuous":  # one prior step from the robot's own new state
        kv = (env.keypoints - keypoints) / env.dt
        start = ref.normalise(env.features(kv))
    else:  # one prior step from its own previous frame
        start = before
    expected = ref.model.decode(ref.encoder(env.command, start), start)
    torch.testing.assert_close(ref.state, expected, rtol=1e-5, atol=1e-5)


def test_drift_anchor_re_anchors_only_the_robots_that_drifted(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref, anchor="drift", reanchor_error=0.5)
    env.step(torch.zeros(2, J))
    far = ref.raw().clone()
    far[1, ref.layout.slices["q"]] += 0.3  # env 1: 0.3 * sqrt(21) = 1.37 rad away
    ref.anchor(torch.arange(2), far)
    before = ref.state.clone()
    keypoints = env.keypoints.clone()
    env.step(torch.zeros(2, J))
    kv = (env.keypoints - keypoints) / env.dt
    start = torch.stack((before[0], ref.normalise(env.features(kv))[1]))
    expected = ref.model.decode(ref.encoder(env.command, start), start)
    torch.testing.assert_close(ref.state, expected, rtol=1e-5, atol=1e-5)


def test_interval_anchor_re_anchors_on_its_period_and_when_drifted(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref, anchor="interval", reanchor_every_s=0.1, reanchor_error=100.0)
    env.step(torch.zeros(2, J))
    env.episode_length_buf[:] = torch.tensor([3, 1])  # after the step: 4 and 2
    before = ref.state.clone()
    keypoints = env.keypoints.clone()
    env.step(torch.zeros(2, J))
    torch.testing.assert_close(  # neither is due: both roll out on their own
        ref.state, ref.model.decode(ref.encoder(env.command, before), before), rtol=1e-5, atol=1e-5
    )
    before = ref.state.clone()
    keypoints = env.keypoints.clone()
    env.step(torch.zeros(2, J))  # env 0 reaches step 5: re-anchored; env 1 (3) is not
    kv = (env.keypoints - keypoints) / env.dt
    start = torch.stack((ref.normalise(env.features(kv))[0], before[1]))
    expected = ref.model.decode(ref.encoder(env.command, start), start)
    torch.testing.assert_close(ref.state, expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("held_s", [0.04, 0.5])
def test_touchdown_anchor_re_anchors_a_robot_that_lands_out_of_its_reference_phase(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact], held_s: float
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref, anchor="touchdown", reanchor_error=100.0)
    env.step(torch.zeros(2, J))
    raw = ref.raw().clone()
    raw[1, ref.layout.slices["height"]] += 0.5  # env 1's reference: both feet in the air
    ref.anchor(torch.arange(2), raw)
    assert env.gait_targets(ref.raw())[0][:, 0].tolist() == [True, False]  # left feet
    # both robots' left feet land now after 0.3 s in the air, their right feet after a tap
    env.last_contact[:], env.last_filtered_contact[:], env.seen_contact[:] = False, False, True
    env.air_time[:] = torch.tensor([[0.3, 0.0], [0.3, 0.0]])
    ref.contact_time[0] = held_s  # env 0's reference foot: down since held_s
    before = ref.state.clone()
    keypoints = env.keypoints.clone()
    env.step(torch.zeros(2, J))
    assert env.contact.all()  # standing: every foot on the floor
    assert env.touchdown.tolist() == [[True, False], [True, False]]
    # env 0 landed within reanchor_phase_tol (0.1 s) of its reference's foot: it rolls on,
    # else it is re-anchored; env 1's reference foot was in the air: re-anchored
    kv = (env.keypoints - keypoints) / env.dt
    robot = ref.normalise(env.features(kv))
    start = torch.stack((before[0] if held_s < 0.1 else robot[0], robot[1]))
    expected = ref.model.decode(ref.encoder(env.command, start), start)
    torch.testing.assert_close(ref.state, expected, rtol=1e-5, atol=1e-5)


def test_touchdown_anchor_needs_the_reference_gait() -> None:
    with pytest.raises(ValueError, match="anchor touchdown needs"):
        TaskConfig(guidance="none", anchor="touchdown")
    with pytest.raises(ValueError, match="gait off"):
        TaskConfig(guidance="gmp", anchor="touchdown", gait=False)


def test_features_constant_in_the_data_are_held_at_their_constant(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref)
    names = ref.layout.names
    pelvis_v = [names.index(f"v_key.pelvis.{a}") for a in "xyz"]
    assert ref.constant[pelvis_v].all()  # the base keypoint's velocity relative to the base
    assert not ref.constant[names.index("q.left_knee_joint")]
    raw = env.features()
    raw[:, pelvis_v] += 0.012  # a measured robot frame, 12 mm/s off the constant
    z = ref.normalise(raw)
    assert torch.count_nonzero(z[:, pelvis_v]) == 0
    knee = names.index("q.left_knee_joint")
    expected = (raw[:, knee] - ref.mean[knee]) / ref.std[knee]
    torch.testing.assert_close(z[:, knee], expected)


def test_gait_terms_pay_for_stepping_with_the_clock(scene: Scene) -> None:
    env = make(scene, guidance="clock")
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    env.episode_length_buf[:] = 19  # after this step t = 0.4 s: clock phase 0.5
    env.contact = torch.ones(2, 2, dtype=torch.bool)  # both feet down
    env.last_contact = env.contact.clone()
    t = env.rewards()
    g = PROFILE.rewards.gait
    # env 0 (moving): left at phase 0.5 (< 0.55: stance), right at 0.0 (stance); the robot
    # stands on both feet -> full match
    assert t["gait_contact"][0] == pytest.approx(g.contact_match.weight)
    # env 1 (standing command): both feet down, heights 0 -> full match, height kernel ~1
    assert t["gait_contact"][1] == pytest.approx(g.contact_match.weight)
    assert t["gait_foot_height"][1] == pytest.approx(g.foot_height.weight, rel=0.05)
    env.episode_length_buf[:] = 29  # t = 0.6 s: left at phase 0.75, in swing
    t = env.rewards()
    assert t["gait_contact"][0] == pytest.approx(0.5 * g.contact_match.weight)
    h = env.foot_heights()[0]
    apex = 0.08 * math.sin(math.pi * (0.75 - 0.55) / 0.45)
    expected = math.exp(-((h[0] - apex) ** 2 + h[1] ** 2) / 0.0025)
    assert t["gait_foot_height"][0] == pytest.approx(g.foot_height.weight * expected, rel=1e-3)
    obs = env.observations()["policy"]
    assert obs.shape[1] == sum(size for _, size in env.obs_layout.policy)


def test_gait_timing_costs_a_tap_while_the_clock_stands(scene: Scene) -> None:
    env = make(scene, guidance="clock")
    place(env, *standing(env))
    env.command[:] = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env.seen_contact[:] = True
    # t = 0.4 s: left at phase 0.5 (stance), right at 0.0 (stance)
    env.episode_length_buf[:] = 19
    env.last_filtered_contact = torch.ones(2, 2, dtype=torch.bool)
    # env 0 lifts its left foot (raw and filtered contact off); env 1 keeps both down
    env.contact = torch.tensor([[False, True], [True, True]])
    env.last_contact = env.contact.clone()
    t = env.rewards()
    w = PROFILE.rewards.gait.timing.weight
    assert w < 0
    assert t["gait_timing"].tolist() == pytest.approx([w, 0.0])
    # t = 0.6 s: left at phase 0.75 (swing): the same lift-off is in phase and costs nothing
    env.episode_length_buf[:] = 29
    assert env.rewards()["gait_timing"].tolist() == pytest.approx([0.0, 0.0])
    # a penalty: ramped in by the penalty curriculum as the regularisation is
    env.episode_length_buf[:] = 19
    env.config = env.config.model_copy(update={"penalty_start": 0.25, "penalty_ramp_steps": 1000})
    assert env.rewards()["gait_timing"].tolist() == pytest.approx([0.25 * w, 0.0])
    env.env_steps = 500
    assert env.rewards()["gait_timing"].tolist() == pytest.approx([0.625 * w, 0.0])


def test_curriculum_widens_the_forward_range_when_tracking_is_good(scene: Scene) -> None:
    env = make(scene, curriculum_vx_start=0.5)
    assert env.vx_max == 0.5 and env.commands_now().vx == (0.0, 0.5)
    env.episode_length_buf[:] = 100
    env.lin_kernel_sum[:] = 50.0  # mean kernel 0.5 < 0.7: stays
    env._update_curriculum(torch.arange(2))
    assert env.vx_max == 0.5
    env.lin_kernel_sum[:] = 90.0  # 0.9 > 0.7: widens by 0.1
    env._update_curriculum(torch.arange(2))
    assert env.vx_max == pytest.approx(0.6)
    env.load_curriculum_state({"vx_max": 1.5})
    assert env.commands_now() == env.config.commands


def test_penalty_curriculum_ramps_the_regularisation_in(scene: Scene) -> None:
    def orientation(env: LocomotionEnv) -> float:
        qpos, qvel = standing(env)
        qpos[:, env.bq + 3 : env.bq + 7] = [math.cos(0.15), math.sin(0.15), 0.0, 0.0]
        place(env, qpos, qvel)
        return float(env.rewards()["orientation"][0])

    full = -6.0 * math.sin(0.3) ** 2
    env = make(scene, penalty_start=0.25, penalty_ramp_steps=1000)
    assert orientation(env) == pytest.approx(0.25 * full, rel=1e-4)
    env.env_steps = 500
    assert orientation(env) == pytest.approx(0.625 * full, rel=1e-4)
    env.load_curriculum_state({"vx_max": 0.6, "env_steps": 5000})
    assert orientation(env) == pytest.approx(full, rel=1e-4)


def test_imitation_gate_scales_the_imitation_terms_by_the_tracking_error(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store

    def terms(
        gate: float | None, yaw: float | None = None, gait: bool = True
    ) -> dict[str, torch.Tensor]:
        ref = reference_from_artifact(store, command, 2)
        env = make(
            scene,
            reference=ref,
            imitation_gate=gate,
            imitation_gate_yaw=yaw,
            imitation_gate_gait=gait,
        )
        qpos, qvel = standing(env)
        qvel[:, env.bv] = 0.2  # forward at 0.2 m/s (upright, heading 0)
        place(env, qpos, qvel)
        ref.anchor(torch.arange(2), env.features())
        env.contact = torch.ones(2, 2, dtype=torch.bool)  # both feet down
        env.last_contact = env.contact.clone()
        env.command[:] = torch.tensor([[0.7, 0.0, 0.0], [0.2, 0.0, 0.3]])
        return env.rewards()

    gated, plain, with_yaw = terms(0.1), terms(None), terms(0.1, 0.5)
    # env 0: 0.5 m/s short of the command, gate exp(-0.25 / 0.1); env 1: on the command
    # (the yaw-rate error is left out of the gate unless imitation_gate_yaw is set: then
    # env 1's 0.3 rad/s short of its yaw command gives exp(-0.09 / 0.5))
    expected = torch.tensor([math.exp(-2.5), 1.0])
    expected_yaw = torch.tensor([math.exp(-2.5), math.exp(-0.18)])
    for key in ("joint_pos", "keypoint_pos", "gait_contact", "gait_foot_height"):
        assert plain[key].min() > 0.1, (key, plain[key])
        torch.testing.assert_close(gated[key], plain[key] * expected, rtol=1e-3, atol=1e-6)
        torch.testing.assert_close(with_yaw[key], plain[key] * expected_yaw, rtol=1e-3, atol=1e-6)
    for key in ("lin_vel_tracking", "ang_vel_tracking", "dof_deviation", "torques"):
        torch.testing.assert_close(gated[key], plain[key])
    # imitation_gate_gait = false: the guidance terms are gated, the gait terms paid in full
    ungated = terms(0.1, gait=False)
    for key in ("joint_pos", "keypoint_pos"):
        torch.testing.assert_close(ungated[key], gated[key])
    for key in ("gait_contact", "gait_foot_height"):
        torch.testing.assert_close(ungated[key], plain[key])
    with pytest.raises(ValueError, match="imitation_gate_gait = false needs imitation_gate"):
        TaskConfig(imitation_gate_gait=False)


def test_tracking_log_reports_the_errors_and_the_gate_paid(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    for gate in (None, 0.1):
        ref = reference_from_artifact(store, command, 2)
        env = make(scene, reference=ref, imitation_gate=gate)
        qpos, qvel = standing(env)
        qvel[:, env.bv] = 0.2  # forward at 0.2 m/s
        qvel[:, env.bv + 5] = 0.1  # yaw rate 0.1 rad/s
        place(env, qpos, qvel)
        ref.anchor(torch.arange(2), env.features())
        env.command[:] = torch.tensor([[0.7, 0.0, 0.0], [0.2, 0.0, 0.3]])
        env.rewards()
        log = tracking_log(env)
        # speed errors 0.5 and 0; yaw-rate errors 0.1 and 0.2
        assert float(log["/tracking/lin_vel_error"]) == pytest.approx(0.25, abs=1e-3)
        assert float(log["/tracking/yaw_rate_error"]) == pytest.approx(0.15, abs=1e-3)
        if gate is None:
            assert "/tracking/imitation_gate" not in log
        else:  # exp(-0.25 / 0.1) and 1
            want = (math.exp(-2.5) + 1.0) / 2
            assert float(log["/tracking/imitation_gate"]) == pytest.approx(want, abs=1e-3)


def test_imitation_gate_is_ramped_in_over_its_steps(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = make(scene, reference=ref, imitation_gate=0.1, imitation_gate_ramp_steps=1000)
    qpos, qvel = standing(env)
    qvel[:, env.bv] = 0.2
    place(env, qpos, qvel)
    ref.anchor(torch.arange(2), env.features())
    env.command[:] = torch.tensor([[0.7, 0.0, 0.0], [0.2, 0.0, 0.0]])
    gate = torch.tensor([math.exp(-2.5), 1.0])  # 0.5 m/s short, on the command

    def joint_pos(steps: float) -> torch.Tensor:
        env.env_steps = steps
        return env.rewards()["joint_pos"]

    plain = joint_pos(0)  # the ramp's start: no gate
    assert float(plain.min()) > 0.1
    torch.testing.assert_close(joint_pos(500), plain * (0.5 + 0.5 * gate), rtol=1e-4, atol=1e-6)
    torch.testing.assert_close(joint_pos(5000), plain * gate, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="imitation_gate_ramp_steps needs imitation_gate"):
        TaskConfig(imitation_gate_ramp_steps=1000)


def test_the_raw_contact_penalties_are_ramped_in_with_the_others(scene: Scene) -> None:
    from gmpctl.locomotion.rewards import PENALTIES

    assert {"flight", "feet_bounce", "feet_slip"} <= set(PENALTIES)
    base = PROFILE.rewards.regularization
    reg = base.model_copy(update={"flight": base.flight.model_copy(update={"weight": -30.0})})
    profile = PROFILE.model_copy(
        update={"rewards": PROFILE.rewards.model_copy(update={"regularization": reg})}
    )
    env = make(scene, profile=profile, penalty_start=0.25, penalty_ramp_steps=1000)
    env.contact = torch.zeros(2, 2, dtype=torch.bool)  # both feet off the floor
    env.seen_contact = torch.ones(2, 2, dtype=torch.bool)
    assert float(env.rewards()["flight"][0]) == pytest.approx(-30.0 * 0.25)
    env.env_steps = 2000
    assert float(env.rewards()["flight"][0]) == pytest.approx(-30.0)


def test_imitation_gate_yaw_without_the_gate_is_a_config_error() -> None:
    with pytest.raises(ValueError, match="imitation_gate_yaw needs imitation_gate"):
        TaskConfig(imitation_gate_yaw=0.5)
    assert TaskConfig(imitation_gate=0.1, imitation_gate_yaw=0.5).imitation_gate_yaw == 0.5


def test_averaged_imitation_gate_reads_the_moving_average_of_the_velocity(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store

    def setup(tau: float | None) -> LocomotionEnv:
        ref = reference_from_artifact(store, command, 2)
        env = make(scene, reference=ref, imitation_gate=0.1, imitation_gate_tau=tau)
        qpos, qvel = standing(env)
        qvel[:, env.bv] = 0.2  # forward at 0.2 m/s (upright, heading 0)
        place(env, qpos, qvel)
        ref.anchor(torch.arange(2), env.features())
        env.contact = torch.ones(2, 2, dtype=torch.bool)
        env.last_contact = env.contact.clone()
        env.command[:] = torch.tensor([[0.7, 0.0, 0.0], [0.2, 0.0, 0.0]])
        return env

    fresh = make(scene, reference=reference_from_artifact(store, command, 2), imitation_gate=0.1)
    torch.testing.assert_close(fresh.gate_velocity, heading_velocity(fresh))  # set at resets
    env, instant = setup(0.1), setup(None)
    env.gate_velocity.zero_()
    average_velocity(env)  # rate dt / tau = 0.2: 0 -> 0.04 -> 0.072 m/s
    average_velocity(env)
    torch.testing.assert_close(env.gate_velocity[:, 0], torch.full((2,), 0.072), atol=2e-4, rtol=0)
    before = instant.gate_velocity.clone()
    average_velocity(instant)  # without tau: the average is not advanced
    torch.testing.assert_close(instant.gate_velocity, before)
    averaged, plain = env.rewards(), instant.rewards()
    v = env.gate_velocity
    expected_avg = torch.exp(-(((v[:, :2] - env.command[:, :2]) ** 2).sum(dim=1)) / 0.1)
    expected_now = torch.exp(
        -(((heading_velocity(env)[:, :2] - env.command[:, :2]) ** 2).sum(1)) / 0.1
    )
    for key in ("joint_pos", "keypoint_pos", "gait_contact", "gait_foot_height"):
        torch.testing.assert_close(
            averaged[key] / expected_avg, plain[key] / expected_now, rtol=1e-3, atol=1e-6
        )
    assert expected_avg[1] < 0.9 and expected_now[1] > 0.99  # on the command now, not on average
    with pytest.raises(ValueError, match="imitation_gate_tau needs imitation_gate"):
        TaskConfig(imitation_gate_tau=0.4)


def test_averaged_yaw_tracking_pays_the_mean_turn_not_the_swing(
    scene: Scene, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, command = command_store

    def setup(averaged: bool) -> LocomotionEnv:
        ref = reference_from_artifact(store, command, 2)
        env = make(
            scene,
            reference=ref,
            imitation_gate=0.1,
            imitation_gate_tau=0.4,
            yaw_tracking_averaged=averaged,
        )
        qpos, qvel = standing(env)
        qvel[:, env.bv + 5] = [1.5, 0.3]  # at a swing's peak, and on the command
        place(env, qpos, qvel)
        env.command[:] = torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, 0.3]])
        env.gate_velocity[:] = torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, -0.5]])
        return env

    averaged, instant = setup(True), setup(False)
    task = averaged.profile.rewards.task
    w, sigma = task.ang_vel_tracking.weight, float(task.ang_vel_tracking.sigma or 1.0)
    got = averaged.rewards()["ang_vel_tracking"]
    yaw_rate = averaged.ang_vel_w[:, 2]
    torch.testing.assert_close(yaw_rate, torch.tensor([1.5, 0.3]), atol=1e-4, rtol=0)
    torch.testing.assert_close(got, w * torch.exp(-torch.tensor([0.0, 0.64]) / sigma))
    now = instant.rewards()["ang_vel_tracking"]
    torch.testing.assert_close(now, w * torch.exp(-((yaw_rate - 0.3) ** 2) / sigma))
    assert got[0] > 0.99 * w and now[0] < 0.01 * w  # swinging through a mean turn on command
    assert got[1] < now[1]  # on command this instant, turning the wrong way on average
    torch.testing.assert_close(averaged._yaw_error, (yaw_rate - 0.3) ** 2)  # the gate's
    with pytest.raises(ValueError, match="yaw_tracking_averaged needs imitation_gate_tau"):
        TaskConfig(imitation_gate=0.1, yaw_tracking_averaged=True)
