"""``gmpctl play``: replay motion of an artifact, as an MCAP log and/or an mp4, or run a
policy live in MuJoCo's viewer (``--viewer``)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from gmpctl.cli.config_file import given, resolve_config
from gmpctl.cli.options import (
    DEFAULT_STORE_PATH,
    ConfigOpt,
    DeviceOpt,
    JsonOpt,
    SeedOpt,
    StoreOpt,
)
from gmpctl.cli.output import Output
from gmpctl.core.device import check_device_spec
from gmpctl.core.errors import InputError

if TYPE_CHECKING:
    from gmpctl.core.motion import Motion
    from gmpctl.core.store import Artifact, ArtifactStore


def play(
    ctx: typer.Context,
    ref: Annotated[str, typer.Argument(help="Artifact holding motion, e.g. motion:unitree_g1.")],
    clip: Annotated[
        str | None, typer.Option("--clip", help="Clip to play (default: the first clip).")
    ] = None,
    video: Annotated[
        Path | None, typer.Option("--video", help="Write an mp4 of the replay here.")
    ] = None,
    mcap: Annotated[
        Path | None, typer.Option("--mcap", help="Write the clip's motion log (MCAP) here.")
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            help="Policy or rollout: write the velocity-tracking figure (commanded vs actual "
            "forward velocity, foot contact forces) here (.png).",
        ),
    ] = None,
    seconds: Annotated[
        float | None,
        typer.Option("--seconds", min=0.0, max=3600.0, help="Play only the first N seconds."),
    ] = None,
    frames: Annotated[
        int, typer.Option("--frames", min=2, help="Frames to generate from a prior.")
    ] = 1000,
    command: Annotated[
        str | None,
        typer.Option(
            "--command", help="Velocity command vx,vy,yaw (m/s, rad/s) for a command encoder."
        ),
    ] = None,
    schedule: Annotated[
        str | None,
        typer.Option(
            "--schedule",
            help="Commands over time for a command encoder: 'TIME:vx,vy,yaw; ...' (s), "
            "e.g. '0:0,0,0; 2:1,0,0; 6:1,0,0.3; 10:0,0,0'.",
        ),
    ] = None,
    width: Annotated[int, typer.Option("--width", min=16, help="Video width in pixels.")] = 640,
    height: Annotated[int, typer.Option("--height", min=16, help="Video height in pixels.")] = 480,
    video_fps: Annotated[
        float,
        typer.Option(
            "--video-fps",
            min=1.0,
            max=1000.0,
            help="Video frame rate: every n-th frame of the clip is rendered (50 Hz clips "
            "at 25 fps: every second one), played in real time.",
        ),
    ] = 25.0,
    viewer: Annotated[
        bool,
        typer.Option(
            "--viewer",
            help="Run a policy live in MuJoCo's interactive viewer, commanded from the "
            "keyboard (needs a display; --command sets the starting command).",
        ),
    ] = False,
    config_file: ConfigOpt = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    device: DeviceOpt = "cpu",
    seed: SeedOpt = 0,
    as_json: JsonOpt = False,
) -> None:
    """Replay a clip of a motion (or rollout) artifact kinematically in MuJoCo.

    Writes an mp4 with --video (offscreen rendering; MUJOCO_GL=egl by default) and/or the
    clip's MCAP motion log with --mcap (for Foxglove). A prior artifact generates --frames
    frames (seeded) from a random training frame and replays them. A command encoder
    generates the reference motion for --command (held for --seconds, default 12) or
    --schedule, with the command logged in the MCAP. A policy artifact is rolled out in
    MuJoCo under --command or --schedule into a rollout artifact (robot, GMP reference, foot
    contact forces); --plot draws the velocity-tracking figure of that rollout.

    --viewer runs a policy live in MuJoCo's viewer instead (nothing is written): arrow keys
    up/down change vx, left/right the yaw rate, ',' and '.' vy, space stops; a fall resets
    the robot, closing the window ends it. It excludes --video, --mcap, --schedule and
    --seconds.

    --config FILE: a TOML file of what to play and how (clip, command, schedule, seconds,
    frames, width, height, video_fps), under the flags given.
    """
    from gmpctl.core.motion import META_PROFILE
    from gmpctl.core.motionlog import write_motion
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.core.store import ArtifactStore
    from gmpctl.play import PlayRequest, PlaySettings, check_request, played

    out = Output(as_json)
    check_device_spec(device)
    flags = {
        "clip": clip,
        "command": command,
        "schedule": schedule,
        "seconds": seconds,
        "frames": frames,
        "width": width,
        "height": height,
        "video_fps": video_fps,
    }
    settings = resolve_config(PlaySettings, config_file, given(ctx, flags), "play")
    clip, command, schedule = settings.clip, settings.command, settings.schedule
    seconds, frames = settings.seconds, settings.frames
    width, height, video_fps = settings.width, settings.height, settings.video_fps
    if video is not None:  # before anything imports mujoco (a policy rollout does)
        os.environ.setdefault("MUJOCO_GL", "egl")
    art = ArtifactStore(store).resolve(ref)
    if viewer:
        _view(out, ArtifactStore(store), art, command, seed, video, mcap, schedule, seconds)
        return
    from gmpctl.core.device import resolve_device

    request = PlayRequest(clip, command, schedule, seconds, frames, seed, resolve_device(device))
    check_request(art, request, plot=plot is not None)
    if video is None and mcap is None and plot is None:
        raise InputError(
            "gmpctl play: nothing to write; give --video FILE.mp4, --mcap FILE "
            "and/or --plot FILE.png"
        )
    if plot is not None and plot.suffix.lower() != ".png":
        raise InputError(f"--plot {plot}: expected a .png file name")
    result_of = played(ArtifactStore(store), art, request)
    name, motion = result_of.name, result_of.motion
    if "rollout" in result_of.extras:
        out.note(
            f"rollout artifact {result_of.extras['rollout']} "
            f"({'fell' if result_of.extras['fell'] else 'stayed up'})"
        )
    result: dict[str, object] = {
        "ok": True,
        "ref": art.ref,
        "clip": name,
        "frames": motion.n_frames,
    }
    if motion.command is not None and art.manifest.kind in ("command", "policy"):
        result["achieved_velocity"] = _achieved(motion)
    result.update(result_of.extras)
    if plot is not None:
        from gmpctl.play import plot_tracking

        if motion.command is None or result_of.foot_force is None:
            raise InputError(f"--plot: clip {name!r} of {art.ref} has no command to plot against")
        result["plot"] = str(plot)
        result["tracking"] = plot_tracking(
            motion, result_of.foot_force, plot, title=f"{art.ref} {name}"
        )
    if mcap is not None:
        write_motion(mcap, motion)
        result["mcap"] = str(mcap)
    if video is not None:
        from gmpctl.play import write_video

        robot = motion.metadata.get(META_PROFILE)
        if not robot:
            raise InputError(f"{art.ref} {name}: the motion names no robot profile to render")
        out.note(f"rendering {motion.n_frames} frames of {name} to {video}")
        result["video_frames"] = write_video(
            motion,
            load_robot_profile(robot),
            video,
            width=width,
            height=height,
            markers=result_of.markers,
            fps=video_fps,
        )
        result["video"] = str(video)
    out.result(
        result,
        lambda con: con.print(
            f"{art.ref} {name}: {motion.n_frames} frames -> "
            f"{', '.join(str(p) for p in (mcap, video, plot) if p)}"
        ),
    )


def _view(
    out: Output,
    store: ArtifactStore,
    art: Artifact,
    command: str | None,
    seed: int,
    video: Path | None,
    mcap: Path | None,
    schedule: str | None,
    seconds: float | None,
) -> None:
    """``--viewer``: the policy live in MuJoCo's viewer until its window closes."""
    if art.manifest.kind != "policy":
        raise InputError(
            f"{art.ref}: --viewer runs a policy artifact; this is a {art.manifest.kind} artifact"
        )
    given = [
        name
        for name, value in (
            ("--video", video),
            ("--mcap", mcap),
            ("--schedule", schedule),
            ("--seconds", seconds),
        )
        if value is not None
    ]
    if given:
        raise InputError(
            f"gmpctl play --viewer: {', '.join(given)} do not apply to the live viewer; "
            "drop them or drop --viewer"
        )
    from gmpctl.core.commands import parse_command
    from gmpctl.play import check_display, run_viewer

    initial = parse_command(command) if command else (0.0, 0.0, 0.0)
    check_display()  # before loading anything
    out.note(f"{art.ref} live in the viewer; close its window to end")
    summary = run_viewer(store, art, seed=seed, initial=initial)
    out.result(
        {"ok": True, "ref": art.ref, "viewer": True, **summary},
        lambda con: con.print(f"{art.ref}: {summary['seconds']} s live, {summary['falls']} falls"),
    )


def _achieved(motion: Motion) -> dict[str, float]:
    """Mean commanded and generated forward speed and yaw rate over the motion."""
    from gmpctl.core.features import FeatureLayout, motion_to_features

    layout = FeatureLayout.of(motion)
    feats = motion_to_features(motion)
    vx, _, yaw = layout.command_index
    cmd = motion.command
    assert cmd is not None
    return {
        "command_vx_mean": float(cmd[:, 0].mean()),
        "vx_mean": float(feats[:, vx].mean()),
        "command_yaw_mean": float(cmd[:, 2].mean()),
        "yaw_rate_mean": float(feats[:, yaw].mean()),
    }
