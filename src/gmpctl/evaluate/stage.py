"""The eval stage: an evaluable artifact vs a reference motion artifact -> an eval artifact.

The evaluated artifact (any kind registered in :mod:`gmpctl.core.evaluable`; the
newest one when no ref is given) yields the motions to score; the reference is the
``--reference`` artifact or, without one, the motion artifact found through the
evaluated artifact's lineage. Clip selections (glob patterns) pick the evaluated and the
reference clips; ``holdout`` leaves every evaluated clip (and any reference clip from
the same source file, e.g. its mirror) out of the reference, for "one clip against
the others". The figures come from :func:`gmpctl.metrics.suite.evaluate_motion`;
MELV uses the robot profile's ``rewards.task.lin_vel_tracking.weight``.

The eval artifact records the metrics and protocol settings and the resolved clip
lists in its config, the evaluated and reference artifacts as inputs, the figures as
metrics, and holds ``report.json`` (everything, with the protocol and DTW matches) and
``distributions.png`` (evaluated vs reference distributions of a few joint angles and
keypoint coordinates).
"""

from __future__ import annotations

import json
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.evaluable import (
    EvalOptions,
    evaluable_kinds,
    select_names,
    to_evaluable,
)
from gmpctl.core.motion import META_PROFILE, META_SOURCE, Motion
from gmpctl.core.motion_artifact import clip_files, load_motions
from gmpctl.core.runner import RunOptions, finish, start
from gmpctl.core.store import Artifact, ArtifactStore, Draft
from gmpctl.evaluate.plot import plot_distributions
from gmpctl.metrics.features import check_comparable, check_same_profile
from gmpctl.metrics.melv import DEFAULT_LIN_VEL_WEIGHT
from gmpctl.metrics.suite import (
    DEFAULT_SEGMENT_SECONDS,
    DEFAULT_STRIDE_SECONDS,
    METRIC_NAMES,
    evaluate_motion,
)

FloatArray = npt.NDArray[np.float64]

STAGE = "eval"
#: Bump when the stage computes something different for the same config.
STAGE_VERSION = 1
REPORT_FILE = "report.json"
PLOT_FILE = "distributions.png"

#: Fewest frames per clip: a covariance and a velocity need two.
MIN_CLIP_FRAMES = 2

FIGURES = {
    "fid": ("JFID", "KFID"),
    "dtw": ("JDTW", "KDTW", "JDTW_per_frame", "KDTW_per_frame"),
    "melv": ("MELV",),
}
NOT_APPLICABLE = "not applicable: the evaluated motion has no velocity command"


@dataclass(frozen=True)
class ClipSelection:
    """Which clips take part (glob patterns; ``None`` = all)."""

    clips: tuple[str, ...] | None = None
    """Evaluated clips."""
    reference_clips: tuple[str, ...] | None = None
    """Reference clips."""
    exclude_reference_clips: tuple[str, ...] = ()
    """Reference clips to leave out."""
    holdout: bool = False
    """Leave the evaluated clips, and reference clips of the same source file, out."""


@dataclass(frozen=True)
class Protocol:
    """The DTW protocol settings."""

    segment_seconds: float = DEFAULT_SEGMENT_SECONDS
    stride_seconds: float = DEFAULT_STRIDE_SECONDS


# --------------------------------------------------------------------------- inputs


def newest_evaluable(store: ArtifactStore) -> Artifact:
    """The most recently created artifact of an evaluable kind."""
    kinds = evaluable_kinds()
    arts = [a for kind in kinds for a in store.artifacts(kind)]
    if not arts:
        raise InputError(
            f"store {store.root}: no artifact of kind {', '.join(kinds)} to evaluate; "
            "run `gmpctl retarget` first or give a REF"
        )
    return max(arts, key=lambda a: a.manifest.created_at)


def check_metrics(metrics: Collection[str]) -> list[str]:
    """The requested metric families, sorted; an ``InputError`` for unknown ones."""
    chosen = sorted({m.strip().lower() for m in metrics if m.strip()})
    unknown = [m for m in chosen if m not in METRIC_NAMES]
    if unknown or not chosen:
        raise InputError(
            f"--metrics {','.join(metrics)!r}: expected a comma-separated subset of "
            f"{','.join(sorted(METRIC_NAMES))}"
        )
    return chosen


def _check_frames(motions: dict[str, Motion], label: str) -> None:
    short = {n: m.n_frames for n, m in motions.items() if m.n_frames < MIN_CLIP_FRAMES}
    if short:
        name, frames = next(iter(short.items()))
        raise InputError(
            f"{label} clip {name!r}: {frames} frame(s); expected at least {MIN_CLIP_FRAMES} "
            "frames per clip"
        )


def _holdout_names(motions: dict[str, Motion], evaluated: dict[str, Motion]) -> list[str]:
    sources = {m.metadata[META_SOURCE] for m in evaluated.values() if META_SOURCE in m.metadata}
    return [
        n
        for n, m in motions.items()
        if n in evaluated or m.metadata.get(META_SOURCE, None) in sources
    ]


def reference_motions(
    art: Artifact, selection: ClipSelection, evaluated: dict[str, Motion]
) -> tuple[dict[str, Motion], list[str]]:
    """The reference clips taking part, and the names left out by exclusions/holdout."""
    names = list(clip_files(art))
    if not names:
        raise InputError(
            f"reference {art.ref}: this {art.manifest.kind} artifact holds no motion; "
            "expected an artifact with clips (a motion artifact)"
        )
    chosen = select_names(names, selection.reference_clips, art.ref, "--reference-clip")
    excluded: list[str] = []
    if selection.exclude_reference_clips:
        patterns = selection.exclude_reference_clips
        excluded = select_names(chosen, patterns, art.ref, "--exclude-reference-clip")
    motions = load_motions(art, [n for n in chosen if n not in excluded])
    if selection.holdout:
        held = _holdout_names(motions, evaluated)
        excluded += held
        motions = {n: m for n, m in motions.items() if n not in held}
    if not motions:
        raise InputError(
            f"reference {art.ref}: every clip is excluded ({', '.join(excluded)}); "
            "expected at least one reference clip"
        )
    return motions, excluded


def lin_vel_weight(motions: Sequence[Motion]) -> tuple[float, str]:
    """MELV's weight: the profile's linear-velocity tracking weight, and where it came from."""
    from gmpctl.core.robot_profile import load_robot_profile

    name = motions[0].metadata.get(META_PROFILE)
    if name is None:
        return DEFAULT_LIN_VEL_WEIGHT, "default (the motion names no robot profile)"
    profile = load_robot_profile(name)
    weight = float(profile.rewards.task.lin_vel_tracking.weight)
    return weight, f"robot profile {profile.name}: rewards.task.lin_vel_tracking.weight"


# --------------------------------------------------------------------------- report


def _name_matches(protocol: dict[str, Any], ev: list[str], ref: list[str]) -> None:
    """Name the evaluated motion and the reference clip of every DTW match (in place)."""
    for record in protocol.get("dtw", {}).get("matches", []):
        record["motion_name"] = ev[record["motion"]]
        for feature in ("J", "K"):
            record[feature]["clip_name"] = ref[record[feature]["clip"]]


def figures(result: dict[str, Any], metrics: list[str]) -> dict[str, Any]:
    """The headline figures of ``result`` for the requested metric families."""
    out: dict[str, Any] = {}
    for family in metrics:
        for key in FIGURES[family]:
            out[key] = result[key]
    if "melv" in metrics and result["MELV"] is None:
        out["MELV_note"] = NOT_APPLICABLE
    return out


def _clip_rows(motions: dict[str, Motion]) -> list[dict[str, Any]]:
    return [
        {"name": n, "frames": m.n_frames, "seconds": round(m.duration, 6)}
        for n, m in motions.items()
    ]


def _side(art: Artifact, motions: dict[str, Motion], **extra: Any) -> dict[str, Any]:
    return {
        "ref": art.ref,
        "id": art.manifest.id,
        "kind": art.manifest.kind,
        **extra,
        "frames": sum(m.n_frames for m in motions.values()),
        "clips": _clip_rows(motions),
    }


# --------------------------------------------------------------------------- stage


@dataclass(frozen=True)
class _Inputs:
    art: Artifact
    ref_art: Artifact
    evaluated: dict[str, Motion]
    reference: dict[str, Motion]
    excluded: list[str]
    found_through: str
    label: str


def _resolve(
    store: ArtifactStore,
    ref: str | None,
    reference_ref: str | None,
    selection: ClipSelection,
    options: EvalOptions,
) -> _Inputs:
    art = store.resolve(ref) if ref else newest_evaluable(store)
    ev = to_evaluable(store, art, options)
    named = ev.named()
    evaluated = {n: named[n] for n in select_names(list(named), selection.clips, art.ref)}
    if reference_ref:
        ref_art, found = store.resolve(reference_ref), "--reference"
    elif ev.reference is not None:
        ref_art, found = ev.reference, "lineage"
    else:
        raise InputError(
            f"{art.ref}: no reference motion found through its lineage; expected --reference "
            "REF (a motion artifact; with --holdout to leave the evaluated clips out of it)"
        )
    reference, excluded = reference_motions(ref_art, selection, evaluated)
    for label, motions in (("evaluated", evaluated), ("reference", reference)):
        _check_frames(motions, label)
        check_same_profile(list(motions.values()), label)
    check_comparable(
        next(iter(evaluated.values())),
        next(iter(reference.values())),
        f"{art.ref} vs reference {ref_art.ref}",
    )
    return _Inputs(art, ref_art, evaluated, reference, excluded, found, ev.label)


def _melv_weight(motions: list[Motion], metrics: list[str]) -> tuple[float | None, str]:
    """The weight MELV needs (None where MELV is not requested or not applicable)."""
    if "melv" not in metrics:
        return None, "MELV not requested"
    if all(m.command is None for m in motions):
        return None, "MELV not applicable: the evaluated motion has no command"
    return lin_vel_weight(motions)


def _config(inputs: _Inputs, metrics: list[str], protocol: Protocol, seed: int) -> dict[str, Any]:
    weight, source = _melv_weight(list(inputs.evaluated.values()), metrics)
    return {
        "metrics": metrics,
        "protocol": {
            "segment_seconds": float(protocol.segment_seconds),
            "stride_seconds": float(protocol.stride_seconds),
            "lin_vel_weight": weight,
            "lin_vel_weight_source": source,
        },
        "evaluated_clips": list(inputs.evaluated),
        "reference_clips": list(inputs.reference),
        "seed": seed,
    }


def _report(
    inputs: _Inputs, config: dict[str, Any], result: dict[str, Any], metrics: list[str]
) -> dict[str, Any]:
    protocol = result["protocol"]
    _name_matches(protocol, list(inputs.evaluated), list(inputs.reference))
    return {
        "figures": figures(result, metrics),
        "evaluated": _side(inputs.art, inputs.evaluated, label=inputs.label),
        "reference": _side(
            inputs.ref_art,
            inputs.reference,
            found_through=inputs.found_through,
            excluded=inputs.excluded,
        ),
        "config": config,
        "protocol": protocol,
    }


def _weight_or_default(weight: float | None) -> float:
    return DEFAULT_LIN_VEL_WEIGHT if weight is None else weight


def run_eval(
    store: ArtifactStore,
    ref: str | None,
    reference_ref: str | None,
    metrics: Collection[str],
    selection: ClipSelection | None = None,
    opts: RunOptions = RunOptions(),
    *,
    protocol: Protocol | None = None,
) -> tuple[Artifact, bool]:
    """Evaluate ``ref`` (newest evaluable when None) against the reference; (artifact, reused)."""
    chosen = check_metrics(metrics)
    selection = selection or ClipSelection()
    protocol = protocol or Protocol()
    options = EvalOptions(clips=selection.clips, seed=opts.seed, device=opts.device)
    inputs = _resolve(store, ref, reference_ref, selection, options)
    config = _config(inputs, chosen, protocol, opts.seed)
    plan = store.plan(
        kind="eval",
        name=opts.name or inputs.art.manifest.name,
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config=config,
        inputs=[inputs.art, inputs.ref_art],
        roles=["evaluated", "reference"],
    )
    run = start(store, plan, force=opts.force)
    if isinstance(run, Artifact):
        return run, True
    evaluated, reference = list(inputs.evaluated.values()), list(inputs.reference.values())
    result = evaluate_motion(
        evaluated,
        reference,
        chosen,
        _weight_or_default(config["protocol"]["lin_vel_weight"]),
        segment_seconds=protocol.segment_seconds,
        stride_seconds=protocol.stride_seconds,
    )
    report = _report(inputs, config, result, chosen)
    with run.draft(seed=opts.seed, device=opts.device, force=opts.force) as draft:
        _write(draft, inputs, report, result, evaluated, reference)
    return finish(draft)


def _write(
    draft: Draft,
    inputs: _Inputs,
    report: dict[str, Any],
    result: dict[str, Any],
    evaluated: list[Motion],
    reference: list[Motion],
) -> None:
    """The eval artifact's report, distribution plot and metrics, into ``draft``."""
    text = json.dumps(report, indent=2, allow_nan=False)
    draft.file(REPORT_FILE).write_text(text + "\n", encoding="utf-8")
    title = (
        f"{inputs.art.ref}: {len(evaluated)} clip(s) vs "
        f"{inputs.ref_art.ref}: {len(reference)} clip(s)"
    )
    plot_distributions(draft.file(PLOT_FILE), evaluated, reference, title)
    draft.metrics.update(report["figures"])
    draft.metrics.update(
        evaluated_clips=len(evaluated),
        reference_clips=len(reference),
        evaluated_frames=report["evaluated"]["frames"],
        reference_frames=report["reference"]["frames"],
    )
    dtw = result.get("protocol", {}).get("dtw", {})
    if dtw:  # DTW skips reference clips shorter than a segment: say how many
        draft.metrics.update(
            dtw_reference_clips_used=dtw["reference_clips_used"],
            dtw_reference_frames_skipped=dtw["reference_frames_skipped"],
        )
