"""The retarget stage: BVH files -> one motion artifact of robot clips (and their mirrors).

Each input file is read and preprocessed (``preprocess``), solved as one
trajectory-level optimisation (``solver``), scored (``quality``) and written as an
MCAP motion log ``clips/<clip>.mcap``. Files are spread over worker processes.
"""

from __future__ import annotations

import dataclasses
import glob
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.errors import InputError
from gmpctl.core.hashing import canonical_json, sha256_file, sha256_text
from gmpctl.core.motion import META_PROFILE, Motion, finite_difference_velocities
from gmpctl.core.motion_artifact import clip_path
from gmpctl.core.robot_profile import DEFAULT_PROFILE, RobotProfile, load_robot_profile
from gmpctl.core.runner import RunOptions, finish, start
from gmpctl.core.skeleton_profile import SkeletonProfile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.human import FEET, HumanMotion
from gmpctl.retarget.preprocess import PreprocessConfig, mirror, preprocess_clip

if TYPE_CHECKING:
    from gmpctl.retarget.solver import RobotTrajectory

STAGE = "retarget"
#: Bump when the algorithm changes what it outputs for the same config.
STAGE_VERSION = 1


class RetargetConfig(BaseModel):
    """Everything that decides the output of ``gmpctl retarget`` (recorded in the manifest)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    profile: str = Field(default=DEFAULT_PROFILE, description="Robot profile name or file.")
    skeleton: str | None = Field(
        default=None, description="Skeleton profile name or file; None detects it per file."
    )
    mirror: bool = Field(default=True, description="Also retarget each clip's left-right mirror.")
    preprocess: PreprocessConfig = Field(
        default_factory=PreprocessConfig, description="Human-side preprocessing."
    )
    solver: SolverConfig = Field(default_factory=SolverConfig, description="The optimisation.")


@dataclass(frozen=True)
class ClipResult:
    """One retargeted clip."""

    name: str
    source: str
    mirrored: bool
    frames: int
    fps: float
    quality: dict[str, Any]
    seconds: float
    motion: Motion | None
    """The robot motion; None once a worker has written it to the artifact draft."""


def expand_inputs(patterns: Sequence[str]) -> list[Path]:
    """Input paths, with glob patterns expanded; every file must exist."""
    paths: list[Path] = []
    for pattern in patterns:
        matches = sorted(glob.glob(pattern)) if glob.has_magic(pattern) else [pattern]
        if not matches:
            raise InputError(f"{pattern}: no file matches")
        for match in matches:
            path = Path(match)
            if not path.is_file():
                raise InputError(f"{path}: no such file (expected a BVH file)")
            paths.append(path)
    if not paths:
        raise InputError("no input files: give one or more BVH files, e.g. data/mocap/*.bvh")
    return paths


def _motion(
    human: HumanMotion, traj: RobotTrajectory, profile: RobotProfile, source: str
) -> Motion:
    lin, ang = finite_difference_velocities(traj.base_pos, traj.base_quat, human.fps)
    return Motion(
        fps=human.fps,
        joint_names=tuple(profile.joints.active),
        keypoint_names=tuple(profile.keypoints),
        foot_names=tuple(getattr(profile.feet, side).keypoint for side in FEET),
        base_pos=traj.base_pos,
        base_quat=traj.base_quat,
        joint_pos=traj.joint_pos,
        base_lin_vel=lin,
        base_ang_vel=ang,
        keypoint_pos=traj.keypoint_pos,
        foot_contact=human.contacts,
        metadata={
            META_PROFILE: profile.name,
            "source": source,
            "skeleton": human.skeleton,
            "clip": human.name,
            "mirrored": str(human.mirrored).lower(),
        },
    )


_WORKER: dict[str, Any] = {}


def _robot(config: RetargetConfig) -> tuple[RobotProfile, Any]:
    from gmpctl.retarget.kinematics import load_robot_kinematics

    key = config.profile
    if _WORKER.get("key") != key:
        profile = load_robot_profile(config.profile)
        _WORKER.update(key=key, profile=profile, robot=load_robot_kinematics(profile))
    return _WORKER["profile"], _WORKER["robot"]


def _solve(human: HumanMotion, config: RetargetConfig, extra: dict[str, Any]) -> ClipResult:
    from gmpctl.retarget.gates import flags
    from gmpctl.retarget.preprocess.contacts import rolling_phases
    from gmpctl.retarget.quality import quality_figures
    from gmpctl.retarget.solver import retarget_clip

    profile, robot = _robot(config)
    start = time.perf_counter()
    traj = retarget_clip(human, robot, config.solver)
    seconds = time.perf_counter() - start
    rolling = rolling_phases(
        human.positions, human.joints, human.contacts, config.solver.rolling_foot_rise
    )
    quality = {**quality_figures(human, traj, profile, rolling), **extra}
    quality["solver"] = dataclasses.asdict(traj.stats)
    quality["flags"] = flags(quality)
    motion = _motion(human, traj, profile, human.source)
    return ClipResult(
        human.name,
        human.source,
        human.mirrored,
        motion.n_frames,
        motion.fps,
        quality,
        seconds,
        motion,
    )


def retarget_file(path: str, config: RetargetConfig, which: str = "both") -> list[ClipResult]:
    """Retarget one BVH file: the clip, its mirror, or both (``which``)."""
    profile, _ = _robot(config)
    pre = preprocess_clip(path, profile, config.skeleton, config.preprocess)
    extra = {"floor_drift": float(pre.floor_drift), "dropped_frames": int(pre.dropped_frames)}
    humans = {"original": [pre.human], "mirror": [mirror(pre.human)]}
    humans["both"] = humans["original"] + humans["mirror"]
    return [_solve(h, config, extra) for h in humans[which]]


Task = tuple[str, RetargetConfig, str, str]


def _task(args: Task) -> list[ClipResult]:
    """A worker's unit: retarget, write the clips' MCAP into the draft folder ``args[3]``.

    Writing in the worker keeps the parent's serial work small and avoids sending the
    motion arrays back between processes.
    """
    from gmpctl.core.motionlog import write_motion

    path, config, which, out_dir = args
    results = retarget_file(path, config, which)
    for res in results:
        assert res.motion is not None
        target = Path(out_dir) / clip_path(res.name)
        target.parent.mkdir(parents=True, exist_ok=True)
        write_motion(target, res.motion)
    return [dataclasses.replace(res, motion=None) for res in results]


def precheck(paths: list[Path], config: RetargetConfig) -> list[SkeletonProfile]:
    """Read every file's BVH and skeleton before any solving, so bad input fails fast.

    Returns the skeleton profile of each file (detected, or the one given).
    """
    from gmpctl.core.skeleton_profile import detect_skeleton, load_skeleton_profile
    from gmpctl.retarget.bvh import parse_bvh

    load_robot_profile(config.profile)
    fixed = load_skeleton_profile(config.skeleton) if config.skeleton else None
    skeletons = []
    for path in paths:
        clip = parse_bvh(path)
        if fixed is None:
            skeletons.append(detect_skeleton(clip.joint_names, source=str(path)))
        else:
            fixed.resolve(clip.joint_names, str(path))
            skeletons.append(fixed)
    return skeletons


def _source_entries(paths: list[Path], skeletons: list[SkeletonProfile]) -> list[dict[str, str]]:
    """Each input's file name and sha256, and the skeleton profile read with it."""
    return [
        {
            "file": p.name,
            "sha256": sha256_file(p),
            "skeleton": sk.name,
            "skeleton_sha256": sha256_text(canonical_json(sk.model_dump(mode="json"))),
        }
        for p, sk in zip(paths, skeletons, strict=True)
    ]


def _check_unique(paths: list[Path]) -> None:
    stems = [p.stem for p in paths]
    dupes = sorted({s for s in stems if stems.count(s) > 1})
    if dupes:
        raise InputError(f"input clips must have distinct file names; repeated: {', '.join(dupes)}")


def plan_config(
    config: RetargetConfig, paths: list[Path], skeletons: list[SkeletonProfile]
) -> dict[str, Any]:
    """The config recorded (and hashed): settings, input file hashes, and the contents of
    the profile that retargeting reads (:meth:`RobotProfile.motion_dict`)."""
    profile = load_robot_profile(config.profile)
    resolved = config.model_dump(mode="json")
    resolved["profile"] = profile.name
    # the sections retargeting reads (TASK_SECTIONS left out: reward tuning keeps motion ids)
    resolved["profile_sha256"] = sha256_text(canonical_json(profile.motion_dict()))
    resolved["sources"] = _source_entries(paths, skeletons)
    return resolved


def _tasks(paths: list[Path], config: RetargetConfig, out_dir: Path, workers: int) -> list[Task]:
    """Largest files first: one task per file (clip and mirror from one preprocessing) when
    there are two files per worker, else one per output clip, to keep every worker busy."""
    ordered = sorted(paths, key=lambda p: -p.stat().st_size)
    split = ["original", "mirror"] if len(paths) < 2 * max(workers, 1) else ["both"]
    kinds = split if config.mirror else ["original"]
    return [(str(p), config, kind, str(out_dir)) for p in ordered for kind in kinds]


def run_parallel(
    paths: list[Path],
    config: RetargetConfig,
    workers: int,
    out_dir: Path,
    on_clip: Callable[[ClipResult], None] | None = None,
) -> list[ClipResult]:
    """Retarget every file (and mirror) on ``workers`` processes into ``out_dir``.

    Results come back in input order. The robot model is loaded before the pool forks,
    so workers start at once.
    """
    tasks = _tasks(paths, config, out_dir, workers)
    _robot(config)
    done: dict[tuple[str, str], list[ClipResult]] = {}
    if workers <= 1 or len(tasks) == 1:
        outputs: Iterator[list[ClipResult]] = map(_task, tasks)
        for task, output in zip(tasks, outputs, strict=True):
            done[(task[0], task[2])] = output
            for res in output:
                if on_clip:
                    on_clip(res)
    else:
        ctx = get_context("fork" if os.name == "posix" else "spawn")
        with ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_die_with_parent
        ) as pool:
            futures = {pool.submit(_task, task): task for task in tasks}
            for future in as_completed(futures):
                task = futures[future]
                done[(task[0], task[2])] = future.result()
                for res in done[(task[0], task[2])]:
                    if on_clip:
                        on_clip(res)
    kinds = list(dict.fromkeys(task[2] for task in tasks))  # "both" yields clip, mirror
    return [res for p in paths for kind in kinds for res in done[(str(p), kind)]]


def _die_with_parent() -> None:
    """Pool worker start-up: on Linux, ask the kernel to kill this worker when the parent
    dies (a SIGKILLed ``gmpctl retarget`` would otherwise leave its workers blocked
    forever)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the parent died before the request took effect
        os._exit(1)


def scalar(value: Any) -> float:
    """A per-foot figure ({left, right, max}) as its worst foot; plain numbers unchanged."""
    return float(value["max"]) if isinstance(value, dict) else float(value)


def summary_metrics(results: list[ClipResult], wall: float) -> dict[str, Any]:
    """Totals, throughput and the worst clip's quality figures."""
    frames = sum(r.frames for r in results)

    def worst(key: str, pick: Callable[[list[float]], float] = max) -> float:
        return pick([scalar(r.quality[key]) for r in results])

    worst_figures = {
        "penetration": worst("penetration"),
        "float": worst("float"),
        "foot_skate": worst("foot_skate"),
        "joint_limit_violations": int(worst("joint_limit_violations", sum)),
        "bone_cosine": worst("bone_cosine", min),
    }
    return {
        "clips": len(results),
        "frames": frames,
        "fps": results[0].fps,
        "wall_seconds": round(wall, 3),
        "frames_per_second": round(frames / wall, 1) if wall > 0 else None,
        "worst": worst_figures,
        "per_clip": {r.name: r.quality for r in results},
        "flagged": {r.name: r.quality["flags"] for r in results if r.quality.get("flags")},
    }


def strict_problem(metrics: dict[str, Any]) -> str | None:
    """``--strict``'s one-line verdict on a motion artifact's metrics (None: every clip
    passes the quality gates). Clips recorded before gates existed are judged on their
    stored figures."""
    from gmpctl.retarget.gates import flags

    flagged = {c: flags(q) for c, q in metrics.get("per_clip", {}).items()}
    flagged = {c: f for c, f in flagged.items() if f}
    if not flagged:
        return None
    clip, first = next(iter(flagged.items()))
    also = ", ".join(f.split(" ", 1)[0] for f in first[1:])
    more = f" (also {also})" if also else ""
    return (
        f"--strict: {len(flagged)} of {len(metrics['per_clip'])} clips miss the quality "
        f"gates; {clip}: {first[0]}{more}"
    )


def run_retarget(
    patterns: Sequence[str],
    config: RetargetConfig,
    store: ArtifactStore,
    opts: RunOptions = RunOptions(),
    *,
    workers: int = 1,
    on_clip: Callable[[ClipResult], None] | None = None,
    strict: bool = False,
) -> tuple[Artifact, bool]:
    """Run the stage; returns the artifact and whether it was reused. ``strict``: a clip
    that misses a quality gate (:mod:`gmpctl.retarget.gates`) is an input error, and
    nothing is committed."""
    paths = expand_inputs(patterns)
    _check_unique(paths)
    skeletons = precheck(paths, config)
    resolved = plan_config(config, paths, skeletons)
    plan = store.plan(
        kind="motion",
        name=opts.name or resolved["profile"],
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config=resolved,
    )
    run = start(store, plan, force=opts.force)
    if isinstance(run, Artifact):
        problem = strict_problem(run.manifest.metrics) if strict else None
        if problem:
            raise InputError(f"{problem} (in the existing {run.ref})")
        return run, True
    with run.draft(seed=opts.seed, device="cpu", force=opts.force) as draft:
        results = run_parallel(paths, config, workers, draft.path, on_clip)
        draft.metrics.update(summary_metrics(results, run.seconds))
        problem = strict_problem(draft.metrics) if strict else None
        if problem:
            raise InputError(f"{problem}; nothing was committed")
    return finish(draft)
