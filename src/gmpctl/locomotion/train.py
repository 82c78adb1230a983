"""PPO training of the locomotion policy with rsl-rl's ``OnPolicyRunner``.

Actor and critic MLPs [512, 256, 128] with ELU, learning rate 1e-3 (the paper's), with
empirical observation normalisation. Training runs in chunks of ``checkpoint_every``
iterations; each chunk ends with a checkpoint (models, optimiser, iteration, history) so
``--resume`` continues an interrupted run. rsl-rl's per-iteration report goes to
``rsl_rl.log`` in the run folder, its TensorBoard logs to ``tensorboard/``.

Data-parallel scale-out (``torchrun --nproc-per-node N -m gmpctl train ...``): every rank
steps its own environments (seeded ``seed + rank``) and rsl-rl averages the gradients;
on a CPU the process group uses gloo (rsl-rl itself only knows NCCL on CUDA devices).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from pydantic import Field

from gmpctl.core.checkpoint import init_weights, resume_runner
from gmpctl.core.ppo import PPOBase, episode_buffers, rsl_rl_config
from gmpctl.core.runs import TENSORBOARD_DIR
from gmpctl.locomotion.env import LocomotionEnv

CHECKPOINT = "checkpoint.pt"
LOG_FILE = "rsl_rl.log"

ChunkCallback = Callable[[int, dict[str, float]], None]


class PPOSettings(PPOBase):
    """PPO settings of the policy (recorded); the network and rates are the paper's."""

    max_iterations: int = Field(default=1500, ge=1, description="PPO iterations.")
    max_minutes: float | None = Field(
        default=None,
        gt=0,
        description="Stop within about one iteration of this many minutes of this "
        "command's wall time (the last chunk is shortened to fit, checkpointed as every "
        "chunk; a resumed run gets the minutes afresh).",
    )
    warm_start_std: float | None = Field(
        default=None,
        gt=0,
        description="With --init-from: restart the action noise at this std (every joint) "
        "instead of keeping the source policy's.",
    )
    symmetry: bool = Field(
        default=False,
        description="Left-right symmetry augmentation (rsl-rl's): every mini-batch also "
        "holds its mirror image, so the policy learns both sides from each sample.",
    )
    mirror_loss: float = Field(
        default=0.0,
        ge=0,
        description="Weight of rsl-rl's mirror loss, the mean squared difference between the "
        "policy's action on a mirrored observation and its mirrored action (0: off). "
        "Augmentation alone does not keep a policy symmetric: once its mirrored actions are "
        "far apart, PPO's ratio on the mirrored samples is clipped and they teach nothing.",
    )


def runner_config(config: PPOSettings) -> dict[str, Any]:
    """rsl-rl's train config, with empirical observation normalisation; with
    ``symmetry``, rsl-rl's symmetry augmentation (every mini-batch plus its mirror image,
    :mod:`gmpctl.locomotion.symmetry`); with ``mirror_loss``, its mirror loss."""
    cfg = rsl_rl_config(config, obs_normalization=True)
    if config.symmetry or config.mirror_loss > 0:
        from gmpctl.locomotion.symmetry import augment

        cfg["algorithm"]["symmetry_cfg"] = {
            "data_augmentation_func": augment,
            "use_data_augmentation": config.symmetry,
            "use_mirror_loss": config.mirror_loss > 0,
            "mirror_loss_coeff": config.mirror_loss,
        }
    return cfg


def _runner_class() -> type:
    from rsl_rl.runners import OnPolicyRunner

    class GlooRunner(OnPolicyRunner):
        """OnPolicyRunner whose multi-process setup also works on CPUs (gloo)."""

        def _configure_multi_gpu(self) -> None:
            world = int(os.getenv("WORLD_SIZE", "1"))
            if world == 1 or str(self.device).startswith("cuda"):
                super()._configure_multi_gpu()
                return
            self.gpu_world_size = world
            self.is_distributed = True
            self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
            self.gpu_global_rank = int(os.getenv("RANK", "0"))
            self.cfg["multi_gpu"] = {
                "global_rank": self.gpu_global_rank,
                "local_rank": self.gpu_local_rank,
                "world_size": world,
            }
            if not torch.distributed.is_initialized():
                torch.distributed.init_process_group(
                    backend="gloo", rank=self.gpu_global_rank, world_size=world
                )

    return GlooRunner


@dataclass(frozen=True)
class AmpData:
    """The expert data of the AMP baseline (:mod:`gmpctl.locomotion.amp`)."""

    folder: Path
    datasets: dict[str, float]
    joint_names: list[str]
    style_scale: float


def make_runner(
    env: LocomotionEnv,
    config: PPOSettings,
    run_dir: Path | None,
    device: str,
    amp: AmpData | None = None,
) -> Any:
    """The runner (rsl-rl prints go to the run folder's log): rsl-rl's ``OnPolicyRunner``,
    or amp-rsl-rl's ``AMPOnPolicyRunner`` with ``amp`` data."""
    log_dir = str(run_dir / TENSORBOARD_DIR) if run_dir is not None else None
    if amp is None:
        return _runner_class()(env, runner_config(config), log_dir=log_dir, device=device)
    from gmpctl.locomotion.amp import AmpEnvView, amp_config, runner_class

    cfg = amp_config(
        runner_config(config), amp.folder, amp.datasets, amp.joint_names, amp.style_scale
    )
    return runner_class()(AmpEnvView(env), cfg, log_dir=log_dir, device=device)


def set_action_std(runner: Any, std: float) -> None:
    """Set every joint's action-noise std of the runner's actor to ``std``."""
    dist = actor_of(runner).distribution
    with torch.no_grad():
        if hasattr(dist, "std_param"):
            dist.std_param.fill_(std)
        else:
            dist.log_std_param.fill_(math.log(std))


def actor_of(runner: Any) -> Any:
    """The actor network of either runner."""
    alg = runner.alg
    return alg.get_policy() if hasattr(alg, "get_policy") else alg.actor


def train_policy(
    env: LocomotionEnv,
    config: PPOSettings,
    *,
    seed: int,
    run_dir: Path,
    resume: bool,
    device: str = "cpu",
    on_chunk: ChunkCallback | None = None,
    amp: AmpData | None = None,
    init: Path | None = None,
    init_layout: dict[str, Any] | None = None,
) -> tuple[Any, list[dict[str, float]], int]:
    """Train; returns the runner, one record per chunk, and the iteration resumed from.
    ``init``: a checkpoint whose actor and critic start a run that has none of its own,
    ``init_layout`` its observation layout (:mod:`gmpctl.locomotion.warm_start`)."""
    torch.manual_seed(seed)
    log = (run_dir / LOG_FILE).open("a", encoding="utf-8")
    with contextlib.redirect_stdout(log):
        runner = make_runner(env, config, run_dir, device, amp)
        path = run_dir / CHECKPOINT
        done, history = _start(runner, env, config, path, resume, device, init, init_layout)
        resumed_from = done
        began_now = time.perf_counter()  # --max-minutes: this invocation's budget
        began_all = began_now - (history[-1]["wall_s"] if history else 0.0)
        per_iteration: float | None = None  # s, measured on this invocation's last chunk
        while done < config.max_iterations:
            n = min(config.checkpoint_every, config.max_iterations - done)
            if config.max_minutes:
                left = 60 * config.max_minutes - (time.perf_counter() - began_now)
                if left <= 0:
                    break
                n = chunk_iterations(n, left, per_iteration)
            began = time.perf_counter()
            runner.current_learning_iteration = done
            env.pop_log()
            runner.learn(n)
            per_iteration = (time.perf_counter() - began) / n
            done += n
            record = _record(runner, env, done, n, time.perf_counter() - began)
            record["wall_s"] = time.perf_counter() - began_all
            history.append(record)
            if getattr(runner, "gpu_global_rank", 0) == 0:
                infos = {"iterations": done, "history": history, "env": env.curriculum_state()}
                part = path.with_name(path.name + ".part")
                runner.save(str(part), infos=infos)
                part.replace(path)  # a reader never sees half a checkpoint
            if on_chunk is not None:
                on_chunk(done, record)
    log.close()
    return runner, history, resumed_from


def _start(
    runner: Any,
    env: LocomotionEnv,
    config: PPOSettings,
    path: Path,
    resume: bool,
    device: str,
    init: Path | None,
    init_layout: dict[str, Any] | None,
) -> tuple[int, list[dict[str, float]]]:
    """Resume from the checkpoint ``path`` or warm-start from ``init``; the iterations
    done and the history so far."""
    if resume and not path.is_file():
        print(
            f"gmpctl: no checkpoint in {path.parent} to resume from: the run starts afresh"
            + (" from its warm start" if init is not None else ""),
            file=sys.stderr,
        )
    if resume and path.is_file():
        infos = resume_runner(runner, path, device)
        history = list(infos["history"])
        env.load_curriculum_state(infos.get("env"))
        return int(infos.get("iterations", history[-1]["iteration"] if history else 0)), history
    if init is not None:
        init_weights(runner, init, device, _layout_adapter(env, init_layout, init))
        if config.warm_start_std is not None:
            set_action_std(runner, config.warm_start_std)
    return 0, []


def chunk_iterations(n: int, left_s: float, per_iteration_s: float | None) -> int:
    """Iterations of the next chunk: ``n``, or fewer where ``--max-minutes`` leaves
    ``left_s`` seconds and an iteration takes ``per_iteration_s`` (None before the first
    chunk has been timed), at least one; so a run stops within about one iteration of its
    budget, not one whole chunk (25 iterations, 3 minutes at 512 environments here) past it."""
    if per_iteration_s is None or per_iteration_s <= 0:
        return n
    return max(1, min(n, int(left_s / per_iteration_s)))


def _layout_adapter(
    env: LocomotionEnv, layout: dict[str, Any] | None, path: Path
) -> Callable[[dict[str, Any]], dict[str, Any]] | None:
    """The checkpoint rewrite for a warm start from another observation layout, or None."""
    target = {"policy": list(env.obs_layout.policy), "critic": list(env.obs_layout.critic)}
    if layout is None or layout == target:
        return None
    from gmpctl.locomotion.warm_start import remap_state

    obs = env.get_observations()
    groups = {g: obs[g] for g in ("policy", "critic")}
    return lambda state: remap_state(state, layout, target, groups, str(path))


def _record(runner: Any, env: LocomotionEnv, done: int, n: int, seconds: float) -> dict[str, float]:
    logs = env.pop_log()
    lengths, rewards = episode_buffers(getattr(runner, "logger", None))
    steps = n * env.num_envs * runner.cfg["num_steps_per_env"]
    if lengths:
        length_s = (sum(lengths) / len(lengths)) * env.dt
    else:
        length_s = logs.get("/episode/length_s", float("nan"))
    record = {
        "iteration": float(done),
        "env_steps": float(done * env.num_envs * runner.cfg["num_steps_per_env"]),
        "episode_length_s": length_s,
        "episode_reward": sum(rewards) / len(rewards) if rewards else float("nan"),
        "steps_per_s": steps / seconds,
        "action_std": float(actor_of(runner).output_std.detach().mean()),
    }
    record.update({k.strip("/").replace("/", "."): v for k, v in logs.items()})
    record.update(
        {f"amp.{k.removesuffix('_log')}": v for k, v in getattr(runner, "last_amp", {}).items()}
    )
    return record
