"""The one hook by which an artifact kind becomes playable by ``gmpctl play``: a function
per kind turns the artifact and what the user asked for (:class:`PlayRequest`) into the
motion to write (:class:`Played`), so the command line never switches on kinds.

Built in: ``motion`` and ``rollout`` (a stored clip), ``prior`` (generated from a random
training frame), ``command`` (the reference the encoder generates under the request's
commands) and ``policy`` (rolled out in MuJoCo into a ``rollout`` artifact). Commands are
made at the artifact's own rate: the prior's feature layout for a command encoder, the
robot profile's control rate for a policy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.store import Artifact, ArtifactStore

#: Kinds that follow velocity commands (``--command`` / ``--schedule``).
COMMANDED = frozenset({"command", "policy"})
#: Kinds whose motion comes with foot contact forces (``--plot``).
WITH_FORCES = frozenset({"policy", "rollout"})


@dataclass(frozen=True)
class PlayRequest:
    """What the user asked ``gmpctl play`` for."""

    clip: str | None = None
    command: str | None = None
    schedule: str | None = None
    seconds: float | None = None
    frames: int = 1000
    seed: int = 0
    device: str = "cpu"


@dataclass
class Played:
    """The motion a hook produced, ready to write."""

    name: str
    motion: Motion
    markers: np.ndarray | None = None
    """``(T, K, 3)`` reference keypoints to draw with the robot (a policy's reference)."""
    foot_force: np.ndarray | None = None
    """``(T, 2)`` foot contact forces, N (policy and rollout)."""
    extras: dict[str, Any] = field(default_factory=dict)
    """Figures for the result (a policy: its rollout artifact's ref, whether it fell)."""


PlayFn = Callable[[ArtifactStore, Artifact, PlayRequest], Played]


def command_frames(request: PlayRequest, fps: float) -> np.ndarray:
    """``(T, 3)`` commands at ``fps`` of ``--command`` (held) or ``--schedule``; lasting
    ``--seconds`` (default: 12 s, or the schedule's last command plus 4 s)."""
    from gmpctl.core.commands import parse_command, parse_schedule, schedule_frames

    items = (
        parse_schedule(request.schedule)
        if request.schedule
        else [(0.0, parse_command(request.command or "1.0"))]
    )
    total = request.seconds if request.seconds is not None else max(12.0, items[-1][0] + 4.0)
    if total <= items[-1][0]:
        raise InputError(
            f"--seconds {total:g}: the schedule's last command starts at {items[-1][0]:g} s; "
            "expected a longer duration"
        )
    return schedule_frames(items, max(2, round(total * fps)), fps).double().numpy()


def _trimmed(motion: Motion, seconds: float | None) -> Motion:
    return motion if seconds is None else motion.slice(0, max(1, round(seconds * motion.fps)))


def _clip(store: ArtifactStore, art: Artifact, request: PlayRequest) -> Played:
    from gmpctl.core.motion_artifact import clip_files, load_motions

    names = list(clip_files(art))
    first = "rollout" if "rollout" in names else (names[0] if names else "")
    name = request.clip or first  # a rollout artifact: the robot, not its reference
    motion = _trimmed(load_motions(art, [name])[name], request.seconds)
    force = None
    if art.manifest.kind == "rollout":
        from gmpctl.locomotion import read_extras

        force = read_extras(art, name)[: motion.n_frames]
    return Played(name, motion, foot_force=force)


def _prior(store: ArtifactStore, art: Artifact, request: PlayRequest) -> Played:
    from gmpctl.prior import generate_motions

    gen = generate_motions(
        art, n=1, frames=request.frames, seed=request.seed, device=request.device
    )
    if not gen:
        raise InputError(f"{art.ref}: the generated motion is not finite (seed {request.seed})")
    return Played("sample0", _trimmed(gen[0], request.seconds))


def _command(store: ArtifactStore, art: Artifact, request: PlayRequest) -> Played:
    from gmpctl.command import command_layout, commanded_motions

    cmd = command_frames(request, command_layout(store, art).fps)
    motions = commanded_motions(store, art, cmd, n=1, seed=request.seed, device=request.device)
    if not motions:
        raise InputError(f"{art.ref}: the generated motion is not finite (seed {request.seed})")
    return Played("commanded", motions[0])


def _policy(store: ArtifactStore, art: Artifact, request: PlayRequest) -> Played:
    from gmpctl.locomotion import profile_of, record_rollout, reference_markers

    rate = profile_of(art).physics.motion_fps
    rollout, rec = record_rollout(store, art, command_frames(request, rate), seed=request.seed)
    return Played(
        "rollout",
        rec.motion,
        markers=reference_markers(rec),
        foot_force=rec.foot_force[: rec.motion.n_frames],
        extras={"rollout": rollout.ref, "fell": rec.fell},
    )


PLAYABLE: dict[str, PlayFn] = {
    "motion": _clip,
    "rollout": _clip,
    "prior": _prior,
    "command": _command,
    "policy": _policy,
}


def check_request(art: Artifact, request: PlayRequest, plot: bool) -> None:
    """The request's options that do not apply to ``art``'s kind, as one-line errors."""
    kind = art.manifest.kind
    if kind not in PLAYABLE:
        raise InputError(
            f"{art.ref}: {kind} artifacts hold no motion to play; expected one of "
            f"{', '.join(sorted(PLAYABLE))}"
        )
    if (request.command or request.schedule) and kind not in COMMANDED:
        raise InputError(
            f"{art.ref}: --command/--schedule need a command or policy artifact; this is a "
            f"{kind} artifact"
        )
    if request.command and request.schedule:
        raise InputError("gmpctl play: give --command or --schedule, not both")
    if plot and kind not in WITH_FORCES:
        raise InputError(f"--plot: needs a policy or rollout artifact; {art.ref} is a {kind}")


def played(store: ArtifactStore, art: Artifact, request: PlayRequest) -> Played:
    """The motion ``art`` plays under ``request`` (its kind's hook)."""
    check_request(art, request, plot=False)
    return PLAYABLE[art.manifest.kind](store, art, request)
