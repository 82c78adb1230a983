"""The train stage: a run resumes with any budget, snapshots, and continues on a machine
that only has the policy artifact (e.g. imported from a bundle)."""

from __future__ import annotations

import shutil
from dataclasses import replace
from types import SimpleNamespace

import pytest
import torch

from gmpctl.core.errors import InputError
from gmpctl.core.runner import RunOptions
from gmpctl.core.runs import RUNS_DIR
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.stage import TrainStageConfig, run_train
from gmpctl.locomotion.train import PPOSettings


def _config(iterations: int) -> TrainStageConfig:
    ppo = PPOSettings(
        num_envs=4, steps_per_env=4, max_iterations=iterations, checkpoint_every=1, hidden=(16,)
    )
    task = TaskConfig(randomization=Randomization.off(), start_from_motion=0.0)
    return TrainStageConfig(task=task, ppo=ppo, threads=1)


def test_resume_continues_snapshots_and_restarts_from_an_artifact(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:
    store, command = command_store
    first, _ = run_train(command.ref, _config(2), store, opts=RunOptions(name="resumable"))
    assert first.manifest.metrics["iterations"] == 2
    # a larger budget continues the same run
    longer, _ = run_train(
        command.ref, _config(3), store, opts=RunOptions(name="resumable", resume=True)
    )
    iterations = [h["iteration"] for h in longer.manifest.metrics["history"]]
    assert iterations == [1.0, 2.0, 3.0]
    # a budget at or below the checkpoint's writes it as it is (a snapshot)
    snap, _ = run_train(
        command.ref, _config(1), store, opts=RunOptions(name="resumable", resume=True)
    )
    assert snap.manifest.metrics["iterations"] == 3
    # ... under the id of the run it is (3 iterations), not of the budget asked for
    assert snap.manifest.config["ppo"]["max_iterations"] == 3
    assert snap.manifest.id == longer.manifest.id
    # without the run folder, --resume starts from the furthest artifact of the run
    shutil.rmtree(store.root / RUNS_DIR)
    again, _ = run_train(
        command.ref, _config(4), store, opts=RunOptions(name="resumable", resume=True)
    )
    iterations = [h["iteration"] for h in again.manifest.metrics["history"]]
    assert iterations == [1.0, 2.0, 3.0, 4.0]


def test_a_run_stopped_by_its_time_budget_is_its_own_artifact(
    command_store: tuple[ArtifactStore, Artifact], monkeypatch: pytest.MonkeyPatch
) -> None:
    from gmpctl.locomotion import train

    store, command = command_store
    clock = iter(range(0, 10_000, 4))  # every reading of the clock 4 s later
    monkeypatch.setattr(train, "time", SimpleNamespace(perf_counter=lambda: float(next(clock))))
    budget = _config(10).model_copy(
        update={"ppo": _config(10).ppo.model_copy(update={"max_minutes": 0.1})}
    )
    opts = RunOptions(name="timed")
    stopped, _ = run_train(command.ref, budget, store, opts=opts)
    done = stopped.manifest.metrics["iterations"]
    assert 1 <= done < 10
    assert stopped.manifest.config["ppo"]["max_iterations"] == done
    # the same command again would empty the unfinished run's folder: refused
    with pytest.raises(InputError, match="--resume"):
        run_train(command.ref, budget, store, opts=opts)
    # --max-minutes is the command's own budget: resumed with it again, the run trains on
    # (it counted the run's total wall time, so a resumed run stopped at once)
    more, _ = run_train(command.ref, budget, store, opts=replace(opts, resume=True))
    assert more.manifest.metrics["iterations"] > done
    monkeypatch.undo()
    full, reused = run_train(command.ref, _config(10), store, opts=replace(opts, resume=True))
    assert not reused and full.manifest.metrics["iterations"] == 10
    assert full.manifest.id != stopped.manifest.id
    # the stopped run's artifact keeps its weights: a later run never rewrites an id
    assert store.by_id(stopped.manifest.id).manifest.metrics["iterations"] == done


def test_init_from_warm_starts_a_new_run_from_a_policy(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:

    from gmpctl.core.checkpoint import load_checkpoint

    store, command = command_store
    source, _ = run_train(command.ref, _config(2), store, opts=RunOptions(name="warm-source"))
    warm, _ = run_train(
        command.ref, _config(1), store, opts=RunOptions(name="warm"), init_from=source.ref
    )
    cold, _ = run_train(command.ref, _config(1), store, opts=RunOptions(name="cold", seed=1))
    m = warm.manifest.metrics
    assert [i.id for i in warm.manifest.inputs] == [command.manifest.id, source.manifest.id]
    assert m["iterations"] == 1  # a new run: its own iterations
    assert m["init_from"] == source.ref
    assert m["init_env_steps"] == source.manifest.metrics["env_steps"] == 32
    assert m["total_env_steps"] == 32 + 16
    src = load_checkpoint(source.file("model.pt"))["actor_state_dict"]
    got = load_checkpoint(warm.file("model.pt"))["actor_state_dict"]
    base = load_checkpoint(cold.file("model.pt"))["actor_state_dict"]
    key = next(k for k in src if k.endswith("weight"))
    # one PPO iteration moves the weights a little from the source's, far less than
    # another seed's fresh initialisation is from them
    moved = (got[key] - src[key]).abs().mean()
    assert moved < 0.25 * (base[key] - src[key]).abs().mean()
    # the observation normaliser came along: it goes on counting from the source's samples
    count = "obs_normalizer.count"
    assert got[count] == src[count] + base[count]


def test_settings_added_later_leave_ids_unchanged_at_their_default() -> None:
    from gmpctl.locomotion.stage import _dump

    plain = _dump(_config(2), {})
    assert "symmetry" not in plain["ppo"]  # the id of a run made before --symmetry existed
    with_symmetry = _config(2).model_copy(
        update={"ppo": _config(2).ppo.model_copy(update={"symmetry": True})}
    )
    assert _dump(with_symmetry, {})["ppo"]["symmetry"] is True


def test_a_warm_start_can_restart_the_action_noise(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:
    from gmpctl.core.checkpoint import load_checkpoint

    store, command = command_store
    source, _ = run_train(command.ref, _config(1), store, opts=RunOptions(name="std-source"))
    config = _config(1)
    config = config.model_copy(
        update={"ppo": config.ppo.model_copy(update={"warm_start_std": 0.3})}
    )
    warm, _ = run_train(
        command.ref, config, store, opts=RunOptions(name="std-warm"), init_from=source.ref
    )
    std = load_checkpoint(warm.file("model.pt"))["actor_state_dict"]["distribution.std_param"]
    assert torch.allclose(std, torch.full_like(std, 0.3), atol=0.02)  # one PPO update on
    assert warm.manifest.config["ppo"]["warm_start_std"] == 0.3


def test_a_warm_start_carries_over_the_blocks_another_task_shares(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:
    """The clock baseline warm-starts a GMP run whose observation adds the reference
    frame and its gait preview: clock_phase means the reference's phase there."""
    from gmpctl.core.checkpoint import load_checkpoint
    from gmpctl.locomotion.warm_start import policy_layout

    store, command = command_store
    base = _config(1)
    clock = base.model_copy(update={"task": base.task.model_copy(update={"guidance": "clock"})})
    source, _ = run_train(command.ref, clock, store, opts=RunOptions(name="from-clock-source"))
    task = base.task.model_copy(update={"gait_phase": True, "gait_preview": (4,)})
    warm, _ = run_train(
        command.ref,
        base.model_copy(update={"task": task}),
        store,
        opts=RunOptions(name="from-clock"),
        init_from=source.ref,
    )
    before = policy_layout(source.file("policy.json"))
    after = policy_layout(warm.file("policy.json"))
    assert before is not None and after is not None
    names = [n for n, _ in after["policy"]]
    assert names[-4:] == ["reference_next", "gait", "clock_phase", "gait_preview"]
    src = load_checkpoint(source.file("model.pt"))["actor_state_dict"]["mlp.0.weight"]
    got = load_checkpoint(warm.file("model.pt"))["actor_state_dict"]["mlp.0.weight"]
    shared = sum(s for n, s in after["policy"][:-4])  # the proprioceptive blocks
    ref = dict(after["policy"])["reference_next"]
    # the shared columns start from the source's (one PPO update moves them a little);
    # the reference's columns started at zero
    assert (got[:, :shared] - src[:, :shared]).abs().mean() < 0.1 * src[:, :shared].abs().mean()
    start = shared + ref
    torch.testing.assert_close(got[:, start : start + 6], src[:, shared:], atol=0.05, rtol=0)
    assert got[:, shared : shared + ref].abs().mean() < 0.1 * src.abs().mean()
