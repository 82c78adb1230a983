"""Finding, reading and validating robot profiles (shipped by name, or any file)."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

from pydantic import (
    ValidationError,
)

from gmpctl.core.errors import InputError
from gmpctl.core.paths import profiles_dir
from gmpctl.core.robot_profile.profile import RobotProfile
from gmpctl.core.robot_profile.sections import ROBOTS_SUBDIR

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

# ---------------------------------------------------------------------- loading


def robots_dir() -> Path:
    """Folder of the shipped robot profiles."""
    return profiles_dir() / ROBOTS_SUBDIR


def list_robot_profiles() -> list[str]:
    """Names of the robot profiles in :func:`robots_dir`, sorted."""
    folder = robots_dir()
    if not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.glob("*.toml") if p.is_file())


def _looks_like_path(name_or_path: str) -> bool:
    return name_or_path.endswith(".toml") or "/" in name_or_path or "\\" in name_or_path


def resolve_robot_profile_path(name_or_path: str) -> Path:
    """The TOML file a profile name or path refers to; InputError if there is none."""
    if _looks_like_path(name_or_path):
        path = Path(name_or_path).expanduser()
        if not path.is_file():
            raise InputError(f"robot profile file not found: {path} (expected an existing .toml)")
        return path
    path = robots_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        names = list_robot_profiles()
        raise InputError(
            f"unknown robot profile '{name_or_path}': expected one of "
            f"{', '.join(names) if names else '(none found)'} (in {robots_dir()}) "
            f"or a path to a .toml file"
        )
    return path


_FIELD_PREFIX_RE = re.compile(r"^([a-z_][a-z0-9_]*(?:\.[a-z0-9_]+)*): (.*)$")


def _format_validation_error(path: Path, exc: ValidationError) -> str:
    """One line: file, dotted field path, what was wrong (validators may add a sub-path)."""
    errors = exc.errors()
    first = errors[0]
    loc = [str(part) for part in first["loc"]]
    msg = str(first["msg"]).removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown field (not in the robot profile schema)"
    elif first["type"] == "missing":
        msg = "required field is missing"
    elif first["type"] != "value_error" and not isinstance(first.get("input"), dict | list):
        msg = f"{msg} (got {first.get('input')!r})"
    sub = _FIELD_PREFIX_RE.match(msg)
    if sub:
        loc.append(sub.group(1))
        msg = sub.group(2)
    where = f"field '{'.'.join(loc)}': " if loc else ""
    more = f" (+{len(errors) - 1} more errors)" if len(errors) > 1 else ""
    return f"{path}: {where}{msg}{more}"


def parse_robot_profile(data: dict[str, Any], source: Path) -> RobotProfile:
    """Validate already-parsed TOML data; errors name ``source`` and the field."""
    try:
        profile = RobotProfile.model_validate(data)
    except ValidationError as exc:
        raise InputError(_format_validation_error(source, exc)) from None
    if profile.name != source.stem:
        raise InputError(
            f"{source}: field 'name': '{profile.name}' must equal the file name '{source.stem}'"
        )
    profile._source = source.resolve()
    return profile


def load_robot_profile(name_or_path: str) -> RobotProfile:
    """Load a robot profile by name (``profiles/robots/<name>.toml``) or by .toml path."""
    path = resolve_robot_profile_path(name_or_path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: TOML syntax error: {exc}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read robot profile: {exc.strerror}") from None
    return parse_robot_profile(data, path)
