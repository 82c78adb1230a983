"""The robot profile a policy was trained under, carried in its artifact.

A policy's observation, action and gait signal depend on its robot profile (feet, gains,
default pose, the toe bodies its gait contacts read), and its id records the hash of that
profile's contents (``profile_sha256``). Training writes the whole resolved profile into
the artifact as ``robot_profile.json``; rollouts, ``play`` and ``eval`` rebuild it from
there, so a policy trained under a profile variant (``GMPCTL_PROFILES``) plays as it was
trained on any machine, without the variant. The file is data (JSON validated by the
profile's schema), never code. Only the robot's model files come from the profile of the
same name here (its ``model`` section names them).

Policies written before the file existed fall back to the profile of that name here; when
its contents hash differently from the recorded ``profile_sha256`` a one-line warning says
so.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gmpctl.core.errors import InputError

if TYPE_CHECKING:
    from gmpctl.core.robot_profile import RobotProfile
    from gmpctl.core.store import Artifact

#: The policy artifact's copy of its robot profile.
PROFILE_FILE = "robot_profile.json"

_warned: set[str] = set()  # artifacts warned about (once per process)


def profile_sha256(profile: RobotProfile) -> str:
    """The hash a policy's recorded config keeps of its profile (rewards, gains, feet...)."""
    from gmpctl.core.hashing import canonical_json, sha256_text

    return sha256_text(canonical_json(profile.task_dict()))


def write_profile(profile: RobotProfile, file: Callable[[str], Path]) -> None:
    """Write ``profile`` (resolved, every field) through ``file``."""
    body = profile.model_dump(mode="json")
    file(PROFILE_FILE).write_text(json.dumps(body, indent=1) + "\n", encoding="utf-8")


def profile_of(art: Artifact) -> RobotProfile:
    """The robot profile policy ``art`` was trained under (see the module docstring)."""
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.core.robot_profile.loading import parse_robot_profile
    from gmpctl.locomotion.stage import settings_of

    here = load_robot_profile(settings_of(art).profile)
    recorded = art.manifest.config.get("profile_sha256")
    if PROFILE_FILE not in {f.path for f in art.manifest.files}:
        if recorded is not None and recorded != profile_sha256(here) and art.ref not in _warned:
            _warned.add(art.ref)
            print(
                f"warning: {art.ref} was trained under other settings of robot profile "
                f"'{here.name}' than {here.source} holds (profile_sha256 {str(recorded)[:12]}, "
                f"here {profile_sha256(here)[:12]}); it may not behave as trained "
                f"(GMPCTL_PROFILES names the profiles folder)",
                file=sys.stderr,
            )
        return here
    path = art.file(PROFILE_FILE)  # checked against the manifest
    try:
        data: Any = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: cannot read the policy's robot profile: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object (a robot profile)")
    profile = parse_robot_profile(data, here.source or path.with_name(f"{here.name}.toml"))
    if recorded is not None and recorded != profile_sha256(profile):
        raise InputError(
            f"{path}: its contents hash to {profile_sha256(profile)[:12]}, the policy "
            f"records profile_sha256 {str(recorded)[:12]}: the file was changed"
        )
    return profile
