"""Content hashing: canonical JSON and sha256 of files and artifact keys."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

_CHUNK = 1 << 20


def _normalise(obj: Any) -> Any:
    """Turn tuples into lists and reject values that have no canonical JSON form."""
    if isinstance(obj, dict):
        return {str(k): _normalise(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_normalise(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"cannot hash non-finite float {obj!r}")
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    raise TypeError(f"cannot hash value of type {type(obj).__name__}")


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys, no whitespace and UTF-8 text: equal data gives equal text."""
    return json.dumps(
        _normalise(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    )


def without_later_defaults(
    dumped: dict[str, Any], later: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """``dumped`` (a config's JSON dump, changed in place and returned) without the
    settings of ``later`` (section, dotted for a nested table -> setting -> default) that
    are at their default:
    settings added after artifacts were first recorded stay out of the hashed config,
    so those artifacts keep their ids."""
    for section, defaults in later.items():
        table: Any = dumped
        for part in section.split("."):  # a dotted section names a nested table
            table = table.get(part, {}) if isinstance(table, dict) else {}
        for key, default in defaults.items():
            if table.get(key, object()) == default:
                del table[key]
    return dumped


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_CHUNK), b""):
            digest.update(block)
    return digest.hexdigest()


def artifact_key(
    kind: str, name: str, stage: str, stage_version: int, config: dict[str, Any], inputs: list[str]
) -> str:
    """The id of an artifact: sha256 of the canonical JSON of what determines its content.

    Timestamps, paths, sizes and the machine are left out, so the same stage
    (and stage version) run on the same inputs with the same resolved config
    gives the same id anywhere. Input order is kept: it can matter to a stage.
    """
    payload = {
        "kind": kind,
        "name": name,
        "stage": stage,
        "stage_version": stage_version,
        "config": config,
        "inputs": list(inputs),
    }
    return sha256_text(canonical_json(payload))
