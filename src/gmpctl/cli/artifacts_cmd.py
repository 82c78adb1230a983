"""``gmpctl artifacts``: list, show, lineage, verify and clean the artifact store."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from rich.tree import Tree

from gmpctl.cli.options import DEFAULT_STORE_PATH, JsonOpt, StoreOpt
from gmpctl.cli.output import Output
from gmpctl.core.errors import InputError
from gmpctl.core.manifest import ARTIFACT_KINDS
from gmpctl.core.refs import REF_HELP
from gmpctl.core.store import ArtifactStore
from gmpctl.core.upkeep import lineage, prunable, remove, verify_artifact

app = typer.Typer(help="Inspect and maintain the artifact store.", no_args_is_help=True)

RefArg = Annotated[str, typer.Argument(help=f"Artifact ref: {REF_HELP}.")]
KindOpt = Annotated[
    str | None, typer.Option("--kind", help=f"Only this kind: {', '.join(ARTIFACT_KINDS)}.")
]


def _check_kind(kind: str | None) -> None:
    if kind is not None and kind not in ARTIFACT_KINDS:
        raise InputError(f"--kind {kind!r}: expected one of {', '.join(ARTIFACT_KINDS)}")


@app.command("ls")
def ls(
    kind: KindOpt = None, store: StoreOpt = DEFAULT_STORE_PATH, as_json: JsonOpt = False
) -> None:
    """List artifacts, oldest first."""
    out = Output(as_json)
    _check_kind(kind)
    if store.exists() and not store.is_dir():
        raise InputError(f"--store {store}: a file, not a store folder")
    if not store.exists():
        raise InputError(f"--store {store}: no such store folder (a stage creates it)")
    st = ArtifactStore(store)
    arts = [a.summary() for a in st.artifacts(kind)]
    broken = [{"path": str(p), "error": e} for p, e in st.broken(kind)]
    for b in broken:
        out.note(f"[yellow]unreadable:[/] {b['error']}")

    def human(con: Console) -> None:
        table = Table("ref", "id", "created", "metrics")
        for a in arts:
            keys = ", ".join(list(a["metrics"])[:4])
            table.add_row(a["ref"], a["id"][:12], a["created_at"][:19], keys)
        con.print(table if arts else f"no artifacts in {store}")

    out.result({"ok": True, "store": str(store), "artifacts": arts, "broken": broken}, human)


@app.command("show")
def show(ref: RefArg, store: StoreOpt = DEFAULT_STORE_PATH, as_json: JsonOpt = False) -> None:
    """Show an artifact's manifest."""
    out = Output(as_json)
    art = ArtifactStore(store).resolve(ref)
    payload = {"ok": True, "path": str(art.path), "manifest": art.manifest.model_dump(mode="json")}
    out.result(payload)


@app.command("lineage")
def lineage_cmd(
    ref: RefArg, store: StoreOpt = DEFAULT_STORE_PATH, as_json: JsonOpt = False
) -> None:
    """Show what an artifact was made from, recursively."""
    out = Output(as_json)
    st = ArtifactStore(store)
    tree = lineage(st, st.resolve(ref))

    def grow(node: dict[str, Any], branch: Tree) -> None:
        for child in node["inputs"]:
            label = child["ref"] + (" [red](missing)[/]" if child.get("missing") else "")
            grow(child, branch.add(label))

    def human(con: Console) -> None:
        root = Tree(tree["ref"])
        grow(tree, root)
        con.print(root)

    out.result({"ok": True, "lineage": tree}, human)


@app.command("verify")
def verify(
    refs: Annotated[
        list[str] | None, typer.Argument(help="Artifacts to check (all if none).")
    ] = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    as_json: JsonOpt = False,
) -> None:
    """Recompute every file hash and the id; exit 2 if anything differs from its manifest."""
    out = Output(as_json)
    st = ArtifactStore(store)
    arts = [st.resolve(r) for r in refs] if refs else st.artifacts()
    report = {a.ref: verify_artifact(a) for a in arts}
    broken = {str(p): [e] for p, e in st.broken()} if not refs else {}
    bad = {k: v for k, v in {**report, **broken}.items() if v}

    def human(con: Console) -> None:
        for ref_, problems in {**report, **broken}.items():
            con.print(f"{'[red]FAIL[/]' if problems else '[green]ok[/]'}  {ref_}")
            for p in problems:
                con.print(f"      {p}")

    out.result({"ok": not bad, "checked": len(report), "problems": bad}, human)
    if bad:
        raise typer.Exit(2)


@app.command("gc")
def gc(
    prune: Annotated[
        bool, typer.Option("--prune", help="Also remove old versions nothing depends on.")
    ] = False,
    runs: Annotated[
        bool,
        typer.Option(
            "--runs",
            help="Also remove the run folders (checkpoints, logs) of runs no live process "
            "owns: finished and killed runs. Their --resume is lost, except train's, which "
            "restarts from its policy artifact.",
        ),
    ] = False,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Only list what would go.")] = False,
    store: StoreOpt = DEFAULT_STORE_PATH,
    as_json: JsonOpt = False,
) -> None:
    """Remove abandoned drafts of interrupted runs (with --prune, unused old versions; with
    --runs, the run folders of runs that are not running). Lists the run folders kept."""
    from gmpctl.core.runs import run_folders

    out = Output(as_json)
    st = ArtifactStore(store)
    paths = st.garbage()
    if prune:
        paths += [a.path for a in prunable(st)]
    folders = run_folders(st.root)
    gone = [f for f in folders if runs and not f.live]
    paths += [f.path for f in gone]
    if not dry_run:
        remove(paths)
    removed = [str(p) for p in paths]
    kept = [
        {"path": str(f.path), "live": f.live, "bytes": f.size} for f in folders if f not in gone
    ]

    def human(con: Console) -> None:
        verb = "would remove" if dry_run else "removed"
        con.print(f"{verb} {len(removed)} folder(s)")
        for p in removed:
            con.print(f"  {p}")
        if kept:
            total = sum(f.size for f in folders if f not in gone) / 1e6
            con.print(f"kept {len(kept)} run folder(s), {total:.1f} MB (--runs removes idle ones)")
            for k in kept:
                con.print(f"  {k['path']}{'  (running)' if k['live'] else ''}")

    out.result({"ok": True, "dry_run": dry_run, "removed": removed, "runs_kept": kept}, human)


@app.command("export")
def export(
    ref: RefArg,
    to: Annotated[
        Path, typer.Option("--to", help="Bundle file to write (.tar.xz).", show_default=False)
    ],
    leave_out: Annotated[
        list[str] | None,
        typer.Option("--leave-out", help="Ancestor kinds to leave out (e.g. motion)."),
    ] = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    as_json: JsonOpt = False,
) -> None:
    """Write an artifact and its lineage (the ancestors the store holds) into one bundle
    file, for `gmpctl artifacts import` in another store."""
    from gmpctl.core.bundle import export_bundle

    out = Output(as_json)
    for kind in leave_out or []:
        _check_kind(kind)
    st = ArtifactStore(store)
    arts = export_bundle(st, st.resolve(ref), to, leave_out=tuple(leave_out or ()))
    payload = {
        "ok": True,
        "bundle": str(to),
        "bytes": to.stat().st_size,
        "artifacts": [a.ref for a in arts],
        "ids": [a.manifest.id for a in arts],
    }

    def human(con: Console) -> None:
        con.print(f"{to}  {payload['bytes']:,} bytes")
        for a in arts:
            con.print(f"  {a.ref}  {a.manifest.id[:12]}")

    out.result(payload, human)


@app.command("import")
def import_(
    bundles: Annotated[list[Path], typer.Argument(help="Bundle files (.tar.xz).")],
    store: StoreOpt = DEFAULT_STORE_PATH,
    as_json: JsonOpt = False,
) -> None:
    """Bring the artifacts of bundles into the store. Every file is checked against its
    manifest first (exit 2 and nothing imported if any differs); artifacts the store
    already holds are kept as they are."""
    from gmpctl.core.bundle import import_bundle

    out = Output(as_json)
    st = ArtifactStore(store)
    done = [(b, a, new) for b in bundles for a, new in import_bundle(st, b)]
    payload = {
        "ok": True,
        "imported": [a.ref for _, a, new in done if new],
        "present": [a.ref for _, a, new in done if not new],
        "ids": [a.manifest.id for _, a, _ in done],
    }

    def human(con: Console) -> None:
        for b, a, new in done:
            con.print(f"{'imported' if new else 'present '}  {a.ref}  ({b.name})")

    out.result(payload, human)
