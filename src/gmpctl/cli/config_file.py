"""Reading a stage's ``--config FILE`` (TOML) into its pydantic config."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from gmpctl.core.errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

M = TypeVar("M", bound=BaseModel)


def given(ctx: Any, values: dict[str, Any]) -> dict[str, Any]:
    """The entries of ``values`` (parameter name -> value) the user set on the command line
    or through the environment, not left at their defaults (``ctx``: the click context)."""
    typed = ("COMMANDLINE", "ENVIRONMENT")  # by name: typer vendors its own click
    return {
        k: v
        for k, v in values.items()
        if getattr(ctx.get_parameter_source(k), "name", None) in typed
    }


def read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: config file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: a directory; expected a TOML config file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the config file ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def resolve_config(
    model: type[M],
    file: Path | None,
    overrides: dict[str, Any],
    where: str = "config",
    base: dict[str, Any] | None = None,
) -> M:
    """Every stage's one resolution order, validated by ``model``: the model's defaults ->
    ``base`` (a preset, or the command's own defaults) -> the ``--config`` file -> the flags
    the user gave (``overrides``); nested tables merge key by key."""
    data = _merge(base or {}, read_toml(file) if file is not None else {})
    data = _merge(data, overrides)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "(root)"
        source = str(file) if file is not None else where
        raise InputError(f"{source}: field {field}: {err['msg']}") from None
