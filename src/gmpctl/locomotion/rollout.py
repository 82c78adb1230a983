"""Rolling a trained policy out in MuJoCo and recording what happened.

The task is the one the policy was trained on (its artifact's config) without domain
randomisation, pushes or observation noise; every environment follows its own command
sequence (no resampling), and a fall ends that environment's recording. Recorded per
policy step: the robot's state (as a :class:`~gmpctl.core.motion.Motion` with its
command), the GMP reference frame it was shown (raw features) and the feet's normal
contact forces.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from gmpctl.core.errors import InputError
from gmpctl.core.motion import META_PROFILE, Motion
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv

#: Frames a recording keeps at least (shorter ones, a fall at once, are dropped).
MIN_FRAMES = 10


@dataclass(frozen=True)
class Recording:
    """One environment's rollout."""

    motion: Motion
    reference: np.ndarray | None
    """``(T, D)`` raw reference features shown to the policy (GMP), or None."""
    foot_force: np.ndarray
    """``(T, 2)`` normal contact force of each foot, N."""
    fell: bool


def _eval_task(art: Artifact, randomized: bool = False) -> tuple[Any, TaskConfig]:
    from gmpctl.locomotion.stage import settings_of

    config = settings_of(art)
    quiet: dict[str, Any] = {"episode_s": 1e6}
    if not randomized:
        quiet["randomization"] = Randomization.off()
    task = config.task.model_copy(update=quiet)
    return config, task


def eval_env(
    store: ArtifactStore, art: Artifact, num_envs: int, *, seed: int = 0, randomized: bool = False
) -> LocomotionEnv:
    """The task policy ``art`` was trained on, without time-outs and (unless
    ``randomized``) without randomisation, pushes or noise, with its GMP reference (from
    the command artifact in its lineage) for ``num_envs`` environments; episodes start
    from the default pose."""
    from gmpctl.locomotion.env import LocomotionEnv
    from gmpctl.locomotion.policy_profile import profile_of
    from gmpctl.locomotion.reference import reference_from_artifact

    _, task = _eval_task(art, randomized)
    reference = None
    if task.guidance == "gmp":
        parents = [i for i in art.manifest.inputs if i.kind == "command"]
        command_art = store.by_id(parents[0].id) if parents else None
        if command_art is None:
            raise InputError(f"{art.ref}: its command artifact is not in store {store.root}")
        reference = reference_from_artifact(store, command_art, num_envs)
    profile = profile_of(art)
    return LocomotionEnv(
        profile, task, num_envs=num_envs, seed=seed, reference=reference, nthread=1
    )


def roll_out(
    store: ArtifactStore,
    art: Artifact,
    commands: np.ndarray,
    *,
    seed: int = 0,
    randomized: bool = False,
) -> list[Recording]:
    """Roll the policy out under ``commands (N, T, 3)``: one environment per sequence
    (``randomized``: with the training's domain randomisation, pushes and noise)."""
    from gmpctl.locomotion.stage import load_policy

    if commands.ndim != 3 or commands.shape[2] != 3:
        raise InputError(f"commands {commands.shape}: expected (N, T, 3)")
    n, frames = commands.shape[0], commands.shape[1]
    env = eval_env(store, art, n, seed=seed, randomized=randomized)
    reference = env.reference
    policy = load_policy(art, env)
    cmd = torch.from_numpy(commands).float()
    env.command[:] = cmd[:, 0]
    if reference is not None:
        reference.anchor(torch.arange(n), env.features())
        env.ref_next = reference.advance(env.command)
    env.to_resample[:] = 10**9
    rec: dict[str, list[Any]] = {
        k: [] for k in ("pos", "quat", "v", "w", "q", "key", "contact", "force", "ref", "cmd")
    }
    alive = np.ones(n, dtype=bool)
    ends = np.full(n, frames)
    with torch.no_grad():
        obs = env.get_observations()
        for t in range(frames):
            rec["ref"].append(env.reference.raw().numpy().copy() if env.reference else None)
            env.command[:] = cmd[:, t]
            obs = env.get_observations()
            _, _, done, _ = env.step(policy(obs["policy"]))
            env.to_resample[:] = 10**9
            for key, value in (
                ("pos", env.base_pos),
                ("quat", env.base_quat),
                ("v", env.lin_vel_w),
                ("w", env.ang_vel_w),
                ("q", env.dof_pos),
                ("key", env.keypoints),
                ("contact", env.contact),
                ("force", env.foot_force.norm(dim=-1)),
                ("cmd", cmd[:, t]),
            ):
                rec[key].append(value.numpy().copy())
            newly = done.numpy() & alive
            ends[newly] = t  # the fall frame shows the reset state: cut before it
            alive &= ~done.numpy()
    return _recordings(rec, ends, alive, env, art, reference is not None)


def _recordings(
    rec: dict[str, list[Any]],
    ends: np.ndarray,
    alive: np.ndarray,
    env: Any,
    art: Artifact,
    gmp: bool,
) -> list[Recording]:
    arr = {k: np.stack(v, axis=1) for k, v in rec.items() if k != "ref"}
    ref = np.stack(rec["ref"], axis=1) if gmp else None
    out = []
    idx = env.idx
    for i, end in enumerate(ends):
        if end < MIN_FRAMES:
            continue
        s = slice(0, int(end))
        motion = Motion(
            fps=1.0 / env.dt,
            joint_names=idx.joint_names,
            keypoint_names=idx.keypoint_names,
            foot_names=(env.profile.feet.left.keypoint, env.profile.feet.right.keypoint),
            base_pos=arr["pos"][i, s].astype(np.float64),
            base_quat=arr["quat"][i, s].astype(np.float64),
            joint_pos=arr["q"][i, s].astype(np.float64),
            base_lin_vel=arr["v"][i, s].astype(np.float64),
            base_ang_vel=arr["w"][i, s].astype(np.float64),
            keypoint_pos=arr["key"][i, s].astype(np.float64),
            foot_contact=arr["contact"][i, s].astype(bool),
            command=arr["cmd"][i, s].astype(np.float64),
            metadata={META_PROFILE: env.profile.name, "source": f"rollout of {art.ref}"},
        )
        out.append(
            Recording(
                motion,
                None if ref is None else ref[i, s].astype(np.float64),
                arr["force"][i, s].astype(np.float64),
                not bool(alive[i]),
            )
        )
    return out


def summary(recordings: list[Recording]) -> dict[str, Any]:
    """Falls and mean commanded vs achieved forward speed (heading frame)."""
    from gmpctl.core.features import FeatureLayout, motion_to_features

    if not recordings:
        return {"rollouts": 0}
    layout = FeatureLayout.of(recordings[0].motion)
    vx = layout.command_index[0]
    speeds = [float(motion_to_features(r.motion)[:, vx].mean()) for r in recordings]
    cmds = [
        float(r.motion.command[:, 0].mean()) for r in recordings if r.motion.command is not None
    ]
    return {
        "rollouts": len(recordings),
        "falls": int(sum(r.fell for r in recordings)),
        "seconds": [round(r.motion.n_frames / r.motion.fps, 2) for r in recordings],
        "command_vx_mean": cmds,
        "vx_mean": speeds,
    }


def write_extras(recording: Recording, file: Any, name: str) -> None:
    """The reference and contact forces of a recording, next to its clip."""
    payload = {
        "foot_normal_force_N": recording.foot_force.round(3).tolist(),
        "fell": recording.fell,
    }
    file(f"extras/{name}.json").write_text(json.dumps(payload) + "\n", encoding="utf-8")


def read_extras(art: Artifact, name: str) -> np.ndarray:
    """``(T, 2)`` foot contact forces of clip ``name`` of a rollout artifact."""
    path = f"extras/{name}.json"
    if path not in {f.path for f in art.manifest.files}:
        raise InputError(f"{art.ref}: no {path} (foot contact forces) for clip {name!r}")
    body = json.loads(art.file(path).read_text(encoding="utf-8"))
    return np.asarray(body["foot_normal_force_N"], dtype=np.float64)


def record_rollout(
    store: ArtifactStore, art: Artifact, commands: np.ndarray, *, seed: int = 0
) -> tuple[Artifact, Recording]:
    """Roll the policy out once under ``commands (T, 3)`` into a ``rollout`` artifact:
    ``clips/rollout.mcap`` (the robot, with its command), ``clips/reference.mcap`` (the
    GMP reference it was shown, rebuilt as motion) and ``extras/rollout.json`` (foot
    contact forces, whether it fell)."""
    from gmpctl.core.features import FeatureLayout, features_to_motion
    from gmpctl.core.motion_artifact import clip_path
    from gmpctl.core.motionlog import write_motion

    recs = roll_out(store, art, commands[None], seed=seed)
    if not recs:
        raise InputError(f"{art.ref}: the robot fell within 0.2 s (seed {seed})")
    rec = recs[0]
    plan = store.plan(
        kind="rollout",
        name=f"{art.manifest.name}-play",
        stage="play",
        stage_version=1,
        config={"commands": np.round(commands, 6).tolist(), "seed": seed},
        inputs=[art],
    )
    found = store.existing(plan)
    if found is not None:
        return found, rec
    with store.draft(plan, seed=seed, device="cpu") as draft:
        write_motion(draft.file(clip_path("rollout")), rec.motion)
        if rec.reference is not None:
            layout = FeatureLayout.of(rec.motion)
            ref = features_to_motion(rec.reference, layout, metadata={"source": "GMP reference"})
            write_motion(draft.file(clip_path("reference")), ref)
        write_extras(rec, draft.file, "rollout")
        draft.metrics.update(summary([rec]))
    assert draft.artifact is not None
    return draft.artifact, rec


def reference_markers(rec: Recording) -> np.ndarray | None:
    """``(T, K, 3)`` world positions of the reference keypoints placed at the robot's base
    and heading (the reference's own base path drifts; its pose relative to the base is
    what the policy is asked to follow)."""
    from gmpctl.core.features import FeatureLayout
    from gmpctl.core.heading import rotate_from_heading

    if rec.reference is None:
        return None
    m = rec.motion
    layout = FeatureLayout.of(m)
    k = len(layout.keypoint_names)
    rel = rec.reference[:, layout.slices["p_key"]].reshape(-1, k, 3)
    world = rotate_from_heading(rel, m.base_quat)
    return np.asarray(world + m.base_pos[:, None, :])
