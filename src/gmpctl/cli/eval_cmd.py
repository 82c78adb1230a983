"""``gmpctl eval``: naturalness (JFID, KFID, JDTW, KDTW) and tracking (MELV) metrics.

One REF (or none) evaluates one artifact. Several REFs evaluate each of them with the
same options (one eval artifact each) and print the figures side by side: one row per
evaluated artifact, one column per figure, the best value of each column marked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from gmpctl.cli.config_file import given, resolve_config
from gmpctl.cli.options import (
    DEFAULT_STORE_PATH,
    ConfigOpt,
    DeviceOpt,
    ForceOpt,
    JsonOpt,
    SeedOpt,
    StoreOpt,
)
from gmpctl.cli.output import Output, artifact_result
from gmpctl.core.device import check_device_spec
from gmpctl.core.errors import InputError
from gmpctl.core.refs import REF_HELP

if TYPE_CHECKING:
    from gmpctl.core.store import Artifact, ArtifactStore

#: Every headline figure, in display order, with its unit / meaning.
FIGURE_TEXT = {
    "JFID": "Fréchet distance of joint angles (rad^2)",
    "KFID": "Fréchet distance of keypoints (m^2)",
    "JDTW": "DTW of joint angles per segment (rad, summed)",
    "KDTW": "DTW of keypoints per segment (m, summed)",
    "JDTW_per_frame": "JDTW / segment frames (rad)",
    "KDTW_per_frame": "KDTW / segment frames (m)",
    "MELV": "mean episode linear-velocity reward",
}
#: Figures where a higher value is better; for every other figure (distances) lower is.
HIGHER_IS_BETTER = frozenset({"MELV"})
#: What marks the best value of a column in the side-by-side table.
BEST_MARK = "*"

Patterns = Annotated[
    list[str] | None,
    typer.Option(
        "--clip",
        help="Evaluate only clips matching this glob pattern (repeatable; default: all).",
        show_default=False,
    ),
]
RefPatterns = Annotated[
    list[str] | None,
    typer.Option(
        "--reference-clip",
        help="Use only reference clips matching this glob pattern (repeatable; default: all).",
        show_default=False,
    ),
]
ExcludePatterns = Annotated[
    list[str] | None,
    typer.Option(
        "--exclude-reference-clip",
        help="Leave reference clips matching this glob pattern out (repeatable).",
        show_default=False,
    ),
]


def _value(value: Any) -> str:
    if value is None:
        return "n/a"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _table(figs: dict[str, Any]) -> Table:
    table = Table("metric", "value", "meaning", title="eval (evaluated vs reference)")
    for key, text in FIGURE_TEXT.items():
        if key in figs:
            note = figs.get("MELV_note") if key == "MELV" and figs[key] is None else text
            table.add_row(key, _value(figs[key]), note)
    return table


def _split_metrics(metrics: str) -> list[str]:
    return [m for m in (part.strip() for part in metrics.split(",")) if m]


def _finite_number(value: Any) -> float | None:
    """``value`` as a float where it is a finite number, else None (null, n/a)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _best_value(rows: Sequence[dict[str, Any]], figure: str) -> float | None:
    values = [v for v in (_finite_number(r.get(figure)) for r in rows) if v is not None]
    if not values:
        return None
    return max(values) if figure in HIGHER_IS_BETTER else min(values)


def comparison_table(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The side-by-side table of several per-artifact eval payloads.

    ``columns``: the figures present in any result, in display order. ``rows``: one per
    result, in order: ``ref`` (the evaluated artifact), ``eval`` (its eval artifact) and
    each column's value (null where missing or not a finite number). ``best``: per
    column, the ``ref`` of the row with the lowest value (the highest for MELV); on a tie
    the first such row; null where no row has a value.
    """
    columns = [k for k in FIGURE_TEXT if any(k in r["figures"] for r in results)]
    rows = [
        {
            "ref": r["evaluated"],
            "eval": r["ref"],
            **{k: _finite_number(r["figures"].get(k)) for k in columns},
        }
        for r in results
    ]
    best: dict[str, str | None] = {}
    for key in columns:
        value = _best_value(rows, key)
        hits = (row["ref"] for row in rows if value is not None and row[key] == value)
        best[key] = next(hits, None)
    return {"columns": columns, "rows": rows, "best": best}


def _side_by_side(table: dict[str, Any]) -> Table:
    """The comparison as a rich table; every row holding a column's best value is marked."""
    columns: list[str] = table["columns"]
    out = Table(
        "ref",
        title="eval (evaluated vs reference), side by side",
        caption=f"{BEST_MARK} best of the column: lowest distance; highest MELV",
    )
    for key in columns:
        out.add_column(key, justify="right")
    best = {k: _best_value(table["rows"], k) for k in columns}
    for row in table["rows"]:
        cells: list[str | Text] = [row["ref"]]
        for key in columns:
            text = _value(row[key])
            if row[key] is not None and row[key] == best[key]:
                cells.append(Text(f"{text} {BEST_MARK}", style="bold green"))
            else:
                cells.append(Text(f"{text}  "))
        out.add_row(*cells)
    return out


def _check_refs(store: ArtifactStore, refs: Sequence[str], name: str | None) -> None:
    """Several REFs: no --name, each artifact named once (an InputError otherwise)."""
    if name is not None:
        raise InputError(
            f"--name {name!r}: names a single eval artifact; with {len(refs)} REFs (a "
            "side-by-side table) leave --name out: each eval artifact takes the name of "
            "the artifact it evaluates"
        )
    seen: dict[str, str] = {}
    for ref in refs:
        art = store.resolve(ref)
        if art.manifest.id in seen:
            first = seen[art.manifest.id]
            how = (
                "is given twice"
                if first.strip() == ref.strip()
                else f"names {art.ref}, as REF {first!r} does"
            )
            raise InputError(f"REF {ref!r} {how}; expected each artifact once")
        seen[art.manifest.id] = ref


def _payload(art: Artifact, reused: bool) -> dict[str, Any]:
    """The per-artifact JSON result of one evaluation."""
    from gmpctl.evaluate import PLOT_FILE, REPORT_FILE

    m = art.manifest
    figs = {k: m.metrics[k] for k in (*FIGURE_TEXT, "MELV_note") if k in m.metrics}
    inputs = {i.role: f"{i.kind}:{i.name}@v{i.version}" for i in m.inputs}
    return {
        **artifact_result(art, reused),
        "evaluated": inputs.get("evaluated"),
        "reference": inputs.get("reference"),
        "figures": figs,
        "evaluated_clips": m.config["evaluated_clips"],
        "reference_clips": m.config["reference_clips"],
        "dtw_reference_clips_used": m.metrics.get("dtw_reference_clips_used"),
        "dtw_reference_frames_skipped": m.metrics.get("dtw_reference_frames_skipped"),
        "report": str(art.file(REPORT_FILE)),
        "plot": str(art.file(PLOT_FILE)),
    }


def _print_one(con: Console, payload: dict[str, Any]) -> None:
    con.print(_table(payload["figures"]))
    note = " (reused; --force recomputes)" if payload["reused"] else ""
    ev, rf = payload["evaluated"], payload["reference"]
    con.print(f"{payload['ref']}: {ev} vs {rf}{note}")
    con.print(
        f"  {len(payload['evaluated_clips'])} evaluated clip(s), "
        f"{len(payload['reference_clips'])} reference clip(s)"
    )
    used = payload.get("dtw_reference_clips_used")
    if used is not None and used < len(payload["reference_clips"]):
        con.print(
            f"  DTW against {used} of them: the others are shorter than a segment "
            f"({payload['dtw_reference_frames_skipped']} frames skipped; --segment-seconds)"
        )
    con.print(f"  plot   {payload['plot']}")
    con.print(f"  report {payload['report']}")


def _print_many(con: Console, results: Sequence[dict[str, Any]], table: dict[str, Any]) -> None:
    con.print(_side_by_side(table))
    notes = {r["figures"]["MELV_note"] for r in results if "MELV_note" in r["figures"]}
    for text in sorted(notes):
        con.print(f"MELV n/a: {text}")
    for r in results:
        note = " (reused; --force recomputes)" if r["reused"] else ""
        con.print(
            f"{r['ref']}: {r['evaluated']} vs {r['reference']}, "
            f"{len(r['evaluated_clips'])} evaluated / {len(r['reference_clips'])} "
            f"reference clip(s){note}"
        )
        con.print(f"  report {r['report']}")


def eval_(
    ctx: typer.Context,
    refs: Annotated[
        list[str] | None,
        typer.Argument(
            help="Artifact(s) to evaluate (default: the newest evaluable one); several REFs "
            f"give a side-by-side table of their figures: {REF_HELP}.",
            metavar="REF",
            show_default=False,
        ),
    ] = None,
    metrics: Annotated[
        str, typer.Option("--metrics", help="Comma-separated subset of fid, dtw, melv.")
    ] = "fid,dtw,melv",
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            "-r",
            help="Reference motion artifact (default: the motion artifact in REF's lineage).",
            show_default=False,
        ),
    ] = None,
    clip: Patterns = None,
    reference_clip: RefPatterns = None,
    exclude_reference_clip: ExcludePatterns = None,
    holdout: Annotated[
        bool,
        typer.Option(
            "--holdout",
            help="Leave the evaluated clips, and reference clips of the same source file "
            "(their mirrors), out of the reference.",
        ),
    ] = False,
    segment_seconds: Annotated[
        float,
        typer.Option("--segment-seconds", min=0.02, max=3600.0, help="DTW segment length in s."),
    ] = 12.0,
    stride_seconds: Annotated[
        float,
        typer.Option(
            "--stride-seconds", min=0.02, max=3600.0, help="DTW reference window stride in s."
        ),
    ] = 1.0,
    name: Annotated[
        str | None,
        typer.Option(
            "--name",
            help="Eval artifact name (default: the evaluated artifact's; one REF only).",
        ),
    ] = None,
    config_file: ConfigOpt = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    device: DeviceOpt = "cpu",
    seed: SeedOpt = 0,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Score motion against reference mocap: naturalness (JFID, KFID, JDTW, KDTW), tracking (MELV).

    REF is any evaluable artifact: motion, rollout, or a kind a later stage registers
    (gmpctl.core.evaluable); without REF the newest one. The reference is --reference
    or else the motion artifact found through REF's lineage. Writes an eval artifact with
    the figures, report.json (protocol, DTW matches) and distributions.png.

    Features per frame: J = the robot profile's active joint angles (rad); K = every
    keypoint minus the base position, rotated into the heading (yaw-only) frame (m).

    JFID / KFID: Fréchet distance between the Gaussians fitted to all frames of all
    evaluated clips and all frames of all reference clips,
    ||mu_e - mu_r||^2 + Tr(S_e + S_r - 2 (S_e S_r)^(1/2)), unbiased covariances.

    JDTW / KDTW: each evaluated clip is cut into consecutive 12 s segments
    (--segment-seconds; a shorter clip is one segment, a shorter remainder is dropped).
    DTW = the least sum of Euclidean frame distances along a monotone alignment path.
    Each segment is compared with reference windows of its length taken every 1 s
    (--stride-seconds) in every reference clip: with a velocity command, the one window
    whose mean heading-frame base (vx, vy) is closest to the mean command; without one,
    the minimum DTW over all windows. JDTW / KDTW = the mean over segments;
    *_per_frame = that divided by the segment length.

    MELV: the mean over episodes (clips) of mean_t w * exp(-4 ||v_xy - c_xy||^2), v_xy the
    heading-frame base velocity, c_xy the command, w the robot profile's
    rewards.task.lin_vel_tracking.weight (3.0 for unitree_g1). Motion without a command
    (retargeted mocap) reports MELV as null: not applicable.

    Clip selection (glob patterns, each option repeatable): --clip, --reference-clip,
    --exclude-reference-clip. One clip against the others:
    gmpctl eval motion:g1 --clip NAME --reference motion:g1 --holdout

    Several REFs give a side-by-side table: each REF is evaluated with the same options
    (one eval artifact each), then one row per evaluated artifact and one column per
    figure, the best of each column marked * (lowest distance, highest MELV). With --json
    one object: "results" (the one-REF payload of each REF, in order) and "table"
    ("columns"; "rows", each with "ref", "eval" and the figures; "best", per figure the
    ref of the best row). Each REF at most once; --name takes one REF only.
    gmpctl eval rollout:a rollout:b --reference motion:g1

    --config FILE: a TOML file of the same settings (metrics, reference, clip,
    reference_clip, exclude_reference_clip, holdout, segment_seconds, stride_seconds),
    under the flags given.
    """
    from gmpctl.core.runner import RunOptions
    from gmpctl.core.store import ArtifactStore
    from gmpctl.evaluate import ClipSelection, EvalSettings, Protocol, run_eval

    out = Output(as_json)
    check_device_spec(device)
    flags = {
        "metrics": metrics,
        "reference": reference,
        "clip": clip,
        "reference_clip": reference_clip,
        "exclude_reference_clip": exclude_reference_clip,
        "holdout": holdout,
        "segment_seconds": segment_seconds,
        "stride_seconds": stride_seconds,
    }
    settings = resolve_config(EvalSettings, config_file, given(ctx, flags), "eval")
    selection = ClipSelection(
        clips=tuple(settings.clip) if settings.clip else None,
        reference_clips=tuple(settings.reference_clip) if settings.reference_clip else None,
        exclude_reference_clips=tuple(settings.exclude_reference_clip or ()),
        holdout=settings.holdout,
    )
    artifacts = ArtifactStore(store)
    several = list(refs or ())
    if len(several) > 1:
        _check_refs(artifacts, several, name)

    def evaluate(ref: str | None) -> dict[str, Any]:
        art, reused = run_eval(
            artifacts,
            ref,
            settings.reference,
            _split_metrics(settings.metrics),
            selection,
            opts=RunOptions(name=name, force=force, seed=seed, device=device),
            protocol=Protocol(settings.segment_seconds, settings.stride_seconds),
        )
        return _payload(art, reused)

    if len(several) <= 1:
        payload = evaluate(several[0] if several else None)
        out.result(payload, lambda con: _print_one(con, payload))
        return

    results: list[dict[str, Any]] = []
    for i, ref in enumerate(several, 1):
        out.note(f"eval {ref} ({i}/{len(several)})")
        try:
            results.append(evaluate(ref))
        except InputError as exc:
            raise InputError(f"REF {ref!r}: {exc}") from exc
    table = comparison_table(results)
    body = {"ok": True, "results": results, "table": table}
    out.result(body, lambda con: _print_many(con, results, table))
