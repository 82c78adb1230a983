"""The evaluable hook: built-in kinds, lineage references, clip selection, registration."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import gmpctl
from gmpctl.core import evaluable
from gmpctl.core.errors import InputError
from gmpctl.core.evaluable import (
    EvalOptions,
    EvaluableMotion,
    evaluable_kinds,
    lineage_motion,
    register_evaluable,
    select_names,
    to_evaluable,
)
from gmpctl.core.motion import Motion
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.evaluate.stage import newest_evaluable, run_eval
from helpers import write_clips

FPS = 50.0


def walk(frames: int = 200, seed: int = 0) -> Motion:
    """A small gait-like motion of a 3-joint, 3-keypoint test robot."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * 1.0 * t + rng.uniform(0, 6)
    base = np.column_stack([t, np.zeros(frames), np.full(frames, 0.8)])
    local = np.stack(
        [
            np.column_stack([0.1 * np.sin(phase + k), 0.1 * k + 0 * t, -0.4 * k + 0 * t])
            for k in range(3)
        ],
        axis=1,
    )
    return Motion(
        fps=FPS,
        joint_names=("hip", "knee", "elbow"),
        keypoint_names=("head", "hand", "foot"),
        foot_names=("foot",),
        base_pos=base,
        base_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        joint_pos=0.4 * np.sin(phase[:, None] + np.array([0.0, 0.8, 2.0])),
        base_lin_vel=np.tile([1.0, 0.0, 0.0], (frames, 1)),
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=base[:, None, :] + local,
        foot_contact=np.zeros((frames, 1), dtype=bool),
        metadata={"profile": "test_bot"},
    )


@pytest.fixture
def registry(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, Any]]:
    """A private copy of the registry, so registrations do not leak between tests."""
    private = {k: v for k, v in evaluable._REGISTRY.items() if k in ("motion", "rollout")}
    monkeypatch.setattr(evaluable, "_REGISTRY", private)
    monkeypatch.setattr(evaluable, "_DISCOVERED", [])
    yield private


def test_motion_and_rollout_are_evaluable_out_of_the_box() -> None:
    assert {"motion", "rollout"} <= set(evaluable_kinds())
    assert "eval" not in evaluable_kinds()


def test_motion_artifact_yields_its_clips(store: ArtifactStore) -> None:
    art = write_clips(store, "g1", {"a": walk(seed=1), "b": walk(seed=2)})
    ev = to_evaluable(store, art, EvalOptions())
    assert ev.names == ["a", "b"] and [m.n_frames for m in ev.motions] == [200, 200]
    np.testing.assert_array_equal(ev.motions[0].joint_pos, walk(seed=1).joint_pos)
    assert ev.reference is None  # retargeted mocap: no motion in its lineage
    assert "motion:g1@v1" in ev.label


def test_clip_patterns_select_clips(store: ArtifactStore) -> None:
    art = write_clips(store, "g1", {"walk_a": walk(), "walk_b": walk(), "run_a": walk()})
    ev = to_evaluable(store, art, EvalOptions(clips=("walk_*",)))
    assert ev.names == ["walk_a", "walk_b"]
    assert select_names(["x", "y", "z"], ["z", "x"], "art") == ["x", "z"]
    with pytest.raises(InputError, match="--clip 'jog'"):
        to_evaluable(store, art, EvalOptions(clips=("jog",)))


def test_reference_is_the_nearest_motion_in_the_lineage(store: ArtifactStore) -> None:
    mocap = write_clips(store, "g1", {"a": walk()})
    derived = write_clips(store, "derived", {"a": walk(seed=3)}, inputs=[mocap])
    prior = write_clips(store, "prior", {}, kind="prior", inputs=[derived])
    policy = write_clips(store, "policy", {}, kind="policy", inputs=[prior])
    rollout = write_clips(store, "run", {"ep0": walk(seed=4)}, kind="rollout", inputs=[policy])
    assert lineage_motion(store, mocap) is None
    found = to_evaluable(store, derived, EvalOptions()).reference
    assert found is not None and found.manifest.id == mocap.manifest.id
    nearest = to_evaluable(store, rollout, EvalOptions()).reference
    assert nearest is not None and nearest.manifest.id == derived.manifest.id


def test_kinds_without_motion_are_refused(store: ArtifactStore) -> None:
    empty = write_clips(store, "empty", {})
    with pytest.raises(InputError, match="holds no motion"):
        to_evaluable(store, empty, EvalOptions())
    other = write_clips(store, "e", {}, kind="eval")
    with pytest.raises(InputError, match="eval artifacts hold no motion") as err:
        to_evaluable(store, other, EvalOptions())
    assert "motion" in str(err.value) and "rollout" in str(err.value)


def test_newest_evaluable_skips_other_kinds(store: ArtifactStore) -> None:
    with pytest.raises(InputError, match="no artifact"):
        newest_evaluable(store)
    write_clips(store, "old", {"a": walk()})
    new = write_clips(store, "new", {"a": walk()}, kind="rollout")
    write_clips(store, "e", {}, kind="eval")
    assert newest_evaluable(store).manifest.id == new.manifest.id


def _generated(store: ArtifactStore, art: Artifact, options: EvalOptions) -> EvaluableMotion:
    """A stand-in for a prior's hook: generates motion from the seed."""
    motions = [walk(150, seed=options.seed + i) for i in range(3)]
    return EvaluableMotion(
        motions=motions,
        names=[f"sample{i}" for i in range(3)],
        reference=lineage_motion(store, art),
        label=f"{art.ref} (3 generated clips)",
    )


def test_registered_kind_is_evaluated_without_touching_the_metric_code(
    store: ArtifactStore, registry: dict[str, Any]
) -> None:
    mocap = write_clips(store, "g1", {"a": walk(seed=1), "b": walk(seed=2)})
    prior = write_clips(store, "cvae", {}, kind="prior", inputs=[mocap])
    with pytest.raises(InputError, match="prior artifacts hold no motion"):
        run_eval(store, prior.ref, None, ["fid", "dtw"])
    register_evaluable("prior", _generated)
    art, reused = run_eval(store, prior.ref, None, ["fid", "dtw"], opts=RunOptions(seed=5))
    assert not reused and art.manifest.config["evaluated_clips"] == [
        "sample0",
        "sample1",
        "sample2",
    ]
    assert [i.id for i in art.manifest.inputs] == [prior.manifest.id, mocap.manifest.id]
    assert art.manifest.config["seed"] == 5
    other_seed, _ = run_eval(store, prior.ref, None, ["fid", "dtw"], opts=RunOptions(seed=6))
    assert other_seed.manifest.id != art.manifest.id


def test_registration_rules(registry: dict[str, Any]) -> None:
    register_evaluable("prior", _generated)
    register_evaluable("prior", _generated)  # the same hook again is fine
    with pytest.raises(ValueError, match="already registered"):
        register_evaluable("prior", evaluable.clip_layout_motion)
    register_evaluable("prior", evaluable.clip_layout_motion, replace=True)
    assert registry["prior"] is evaluable.clip_layout_motion


def test_hook_names_must_match_motions() -> None:
    bad = EvaluableMotion(motions=[walk(), walk()], reference=None, label="x", names=["a", "a"])
    with pytest.raises(InputError, match="distinct name"):
        bad.named()
    assert list(EvaluableMotion([walk()], None, "y").named()) == ["clip0"]


def test_subpackage_evaluable_modules_are_discovered(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, registry: dict[str, Any], store: ArtifactStore
) -> None:
    package = tmp_path / "fakestage"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "evaluable.py").write_text(
        "from gmpctl.core.evaluable import clip_layout_motion, register_evaluable\n"
        "register_evaluable('command', clip_layout_motion)\n"
    )
    monkeypatch.setattr(gmpctl, "__path__", [*gmpctl.__path__, str(tmp_path)])
    monkeypatch.delitem(sys.modules, "gmpctl.fakestage", raising=False)
    monkeypatch.delitem(sys.modules, "gmpctl.fakestage.evaluable", raising=False)
    art = write_clips(store, "enc", {"a": walk()}, kind="command")
    try:
        assert to_evaluable(store, art, EvalOptions()).names == ["a"]
        assert "command" in evaluable_kinds()
    finally:
        sys.modules.pop("gmpctl.fakestage.evaluable", None)
        sys.modules.pop("gmpctl.fakestage", None)


def test_eval_of_a_rollout_uses_the_generic_stage(store: ArtifactStore) -> None:
    mocap = write_clips(store, "g1", {"a": walk(300, seed=1)})
    write_clips(store, "run", {"ep0": walk(300, seed=2)}, kind="rollout", inputs=[mocap])
    art, _ = run_eval(store, None, None, ["fid", "dtw", "melv"])
    report = json.loads(art.file("report.json").read_text())
    assert report["evaluated"]["kind"] == "rollout"
    assert report["reference"]["ref"] == mocap.ref
    assert report["figures"]["MELV"] is None  # no command, and an unknown profile is fine then
