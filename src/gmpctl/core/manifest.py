"""The artifact manifest: a versioned, validated record of what an artifact is and came from."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path, PurePosixPath
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from gmpctl.core.errors import InputError

#: Bump when the manifest layout changes; manifests of another version are refused.
SCHEMA_VERSION = 1
MANIFEST_NAME = "manifest.json"

ArtifactKind = Literal["motion", "prior", "command", "policy", "eval", "rollout"]
ARTIFACT_KINDS: tuple[str, ...] = ("motion", "prior", "command", "policy", "eval", "rollout")

MetricValue = float | int | str | bool | None | list[Any] | dict[str, Any]


def check_relative_path(path: str) -> str:
    """Accept only a plain relative POSIX path that stays inside its folder."""
    pure = PurePosixPath(path)
    if not path or "\\" in path or pure.is_absolute() or ".." in pure.parts or path.startswith("~"):
        raise ValueError(f"file path {path!r} must be relative and stay inside the artifact")
    if pure.parts and pure.parts[0] == MANIFEST_NAME:
        raise ValueError(f"file path {path!r} is reserved for the manifest")
    return pure.as_posix()


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FileEntry(_Strict):
    path: str = Field(description="Path relative to the artifact folder (POSIX separators).")
    sha256: str = Field(description="sha256 of the file's bytes, hex.")
    size: int = Field(ge=0, description="Size in bytes.")

    @field_validator("path")
    @classmethod
    def _inside(cls, value: str) -> str:
        return check_relative_path(value)


class InputRef(_Strict):
    kind: ArtifactKind = Field(description="Kind of the input artifact.")
    id: str = Field(description="Full id (sha256) of the input artifact.")
    name: str = Field(description="Name of the input artifact when it was used.")
    version: int = Field(ge=1, description="Version of the input artifact when it was used.")
    role: str = Field(default="input", description="What the stage used it for.")


class Provenance(_Strict):
    gmpctl_version: str = Field(description="gmpctl version that wrote the artifact.")
    git_commit: str | None = Field(description="Commit of the source checkout, if run from one.")
    git_dirty: bool | None = Field(description="Whether that checkout had uncommitted changes.")
    command: str = Field(description="The command line that produced the artifact.")
    python: str = Field(description="Python version.")
    platform: str = Field(description="Operating system and machine.")
    inputs_verified: bool = Field(
        default=True,
        description="Whether the input files were checked against their manifests when read "
        "(false under `gmpctl --no-verify`).",
    )


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name an artifact (None: it can)."""
    if not name or "/" in name or "@" in name or ":" in name or name.startswith("."):
        return f"name {name!r} must be non-empty without '/', '@', ':' or a leading '.'"
    if len(name) > 100 or any(ord(c) < 32 for c in name):
        return f"name {name!r}: at most 100 printable characters"
    return None


class Manifest(_Strict):
    schema_version: int = Field(description="Manifest schema version; checked on load.")
    kind: ArtifactKind = Field(description="Artifact kind.")
    id: str = Field(description="sha256 of kind, name, stage, stage version, config and input ids.")
    name: str = Field(description="Human name; versions count per (kind, name).")
    version: int = Field(ge=1, description="1, 2, ... per (kind, name), in order of creation.")
    stage: str = Field(description="The stage that produced it (retarget, fit-prior, ...).")
    stage_version: int = Field(ge=1, description="Version of that stage's algorithm.")
    created_at: datetime = Field(description="UTC creation time.")
    provenance: Provenance = Field(description="Who and what produced the artifact.")
    config: dict[str, Any] = Field(description="The fully resolved config of the stage.")
    inputs: list[InputRef] = Field(default_factory=list, description="Input artifacts.")
    files: list[FileEntry] = Field(default_factory=list, description="Files and their hashes.")
    metrics: dict[str, MetricValue] = Field(default_factory=dict, description="Key figures.")
    seed: int | None = Field(default=None, description="Random seed used.")
    device: str | None = Field(default=None, description="Torch device used, if any.")

    @field_validator("name")
    @classmethod
    def _name_ok(cls, value: str) -> str:
        problem = name_problem(value)
        if problem:
            raise ValueError(problem)
        return value

    @property
    def short_id(self) -> str:
        return self.id[:12]

    @property
    def ref(self) -> str:
        return f"{self.kind}:{self.name}@v{self.version}"

    @property
    def folder_name(self) -> str:
        return f"{self.name}-{self.short_id}"

    def to_json(self) -> str:
        return self.model_dump_json(indent=2) + "\n"


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "(root)"
    return f"field {where}: {err['msg']}"


def load_manifest(path: Path) -> Manifest:
    """Read and validate a manifest; any problem is an InputError naming the file."""
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: manifest not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: corrupted manifest, not valid JSON ({exc})") from None
    if not isinstance(raw, dict):
        raise InputError(f"{path}: corrupted manifest, expected a JSON object")
    version = raw.get("schema_version")
    if version != SCHEMA_VERSION:
        raise InputError(
            f"{path}: manifest schema_version {version!r}, this gmpctl reads {SCHEMA_VERSION}"
        )
    try:
        return Manifest.model_validate(raw)
    except ValidationError as exc:
        raise InputError(f"{path}: corrupted manifest, {_first_error(exc)}") from None
