"""``gmpctl profiles``: the robot and human-skeleton profiles gmpctl knows."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from gmpctl.cli.options import DEFAULT_PROFILE, JsonOpt, ProfileOpt
from gmpctl.cli.output import Output
from gmpctl.core.paths import profiles_dir

app = typer.Typer(help="List and show robot and skeleton profiles.", no_args_is_help=True)


@app.command("ls")
def ls(as_json: JsonOpt = False) -> None:
    """List robot profiles and human skeleton profiles."""
    from gmpctl.core.robot_profile import list_robot_profiles
    from gmpctl.core.skeleton_profile import list_skeleton_profiles

    out = Output(as_json)
    robots, skeletons = list_robot_profiles(), list_skeleton_profiles()

    def human(con: Console) -> None:
        table = Table("kind", "name")
        for r in robots:
            table.add_row("robot", r)
        for s in skeletons:
            table.add_row("skeleton", s)
        con.print(table)

    payload = {"ok": True, "dir": str(profiles_dir()), "robots": robots, "skeletons": skeletons}
    out.result(payload, human)


@app.command("show")
def show(
    name: Annotated[str, typer.Argument(help="Profile name or path to a profile file.")],
    skeleton: Annotated[
        bool, typer.Option("--skeleton", help="Show a human skeleton profile, not a robot.")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Show one profile, fully resolved (robot by default; --skeleton for a skeleton)."""
    from gmpctl.core.robot_profile import list_robot_profiles, load_robot_profile
    from gmpctl.core.skeleton_profile import list_skeleton_profiles, load_skeleton_profile

    out = Output(as_json)
    if not skeleton and name in list_skeleton_profiles() and name not in list_robot_profiles():
        skeleton = True
    prof = load_skeleton_profile(name) if skeleton else load_robot_profile(name)
    data = prof.model_dump(mode="json")
    kind = "skeleton" if skeleton else "robot"
    payload = {"ok": True, "kind": kind, "name": name, "profile": data}
    if not skeleton:
        payload["active_joints"] = list(getattr(prof, "active_joint_names", []) or [])
    out.result(payload)


@app.command("check")
def check(
    skeleton: Annotated[str, typer.Argument(help="Skeleton profile name or file.")],
    bvh: Annotated[Path, typer.Option("--bvh", help="A BVH file of that skeleton.")],
    profile: ProfileOpt = DEFAULT_PROFILE,
    image: Annotated[
        Path | None,
        typer.Option("--image", help="Write a PNG of the rest pose beside the robot's."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Check a skeleton profile against a BVH file before retargeting: bone lengths in
    metres, detected up and forward axes, left/right sides, proportions; exit 2 on any
    problem (the report is printed first)."""
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.core.skeleton_profile import load_skeleton_profile
    from gmpctl.retarget import check_profile

    out = Output(as_json)
    report = check_profile(
        load_skeleton_profile(skeleton), bvh, load_robot_profile(profile), image
    ).to_dict()

    def human(con: Console) -> None:
        table = Table("segment", "length (m)", title=f"{report['skeleton']} on {bvh.name}")
        for name, length in report["bone_lengths_m"].items():
            table.add_row(name, f"{length:.3f}")
        con.print(table)
        axes = report["axes"]
        con.print(
            f"rest height {report['rest_height_m']:.2f} m; up {axes['up_detected']} "
            f"(profile {axes['up_axis']}), forward {axes['forward_detected']} "
            f"(profile {axes['forward_axis']})"
        )
        con.print(
            f"left on the left: legs {report['side_share_legs']:.0%} of frames, arms "
            f"{report['side_share_arms']:.0%}; proportions {report['proportions']}, "
            f"shoulder width {report['shoulder_width']:.2f}x"
        )
        if "image" in report:
            con.print(f"image: {report['image']}")
        for problem in report["problems"]:
            con.print(f"problem: {problem}")
        con.print("ok" if report["ok"] else f"{len(report['problems'])} problem(s)")

    out.result(report, human)
    if not report["ok"]:
        raise typer.Exit(2)
