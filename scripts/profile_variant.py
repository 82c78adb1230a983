"""A copy of the profiles folder with some robot-profile values replaced, for an
experiment run with ``GMPCTL_PROFILES=DIR`` (the shipped profiles stay as they are).

Usage: ``python scripts/profile_variant.py --out DIR --robot unitree_g1
--set 'rewards.gait.contact_match.weight=3.0' [--set ...]``. Each ``--set`` names a
table path and a key of an inline table or a plain key; the line that defines it is
rewritten (a plain key the table does not hold yet, a setting at its default such as
``feet.left.toe="left_toe"``, is added to it) and the result is validated by loading the
profile.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
from pathlib import Path

from gmpctl.core.paths import PROFILES_ENV, profiles_dir


def _set(text: str, dotted: str, value: str) -> str:
    *table, key = dotted.split(".")
    if len(table) >= 1:  # an inline table `name = { weight = ... }` under [table[:-1]]
        section, name = ".".join(table[:-1]), table[-1]
        head = re.search(rf"(?m)^\[{re.escape(section)}\]$", text)
        if head:
            pattern = re.compile(
                rf"(?m)^({re.escape(name)} = \{{.*?\b{re.escape(key)} = )([^,}}]+)"
            )
            match = pattern.search(text, head.end())
            if match:
                old = match.group(2)
                tail = old[len(old.rstrip()) :]  # keep the spacing before `}`
                return text[: match.start(2)] + value + tail + text[match.end(2) :]
        head = re.search(rf"(?m)^\[{re.escape('.'.join(table))}\]$", text)
        if head:
            nxt = re.compile(r"(?m)^\[").search(text, head.end())
            end = nxt.start() if nxt else len(text)
            pattern = re.compile(rf"(?m)^({re.escape(key)} = )(.*)$")
            match = pattern.search(text, head.end(), end)
            if match:
                return text[: match.start(2)] + value + text[match.end(2) :]
            # a setting the table does not hold yet (one at its default): added to it
            return text[: head.end()] + f"\n{key} = {value}" + text[head.end() :]
    raise SystemExit(f"--set {dotted}: no such entry in the profile")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--robot", default="unitree_g1")
    parser.add_argument("--set", action="append", default=[], dest="sets")
    args = parser.parse_args()
    if args.out.exists():
        shutil.rmtree(args.out)
    shutil.copytree(profiles_dir(), args.out)
    path = args.out / "robots" / f"{args.robot}.toml"
    text = path.read_text(encoding="utf-8")
    for item in args.sets:
        dotted, value = item.split("=", 1)
        text = _set(text, dotted.strip(), value.strip())
    path.write_text(text, encoding="utf-8")
    os.environ[PROFILES_ENV] = str(args.out)
    from gmpctl.core.robot_profile import load_robot_profile

    profile = load_robot_profile(args.robot)
    print(f"{path}: {', '.join(args.sets)}; rewards.gait = {profile.rewards.gait.model_dump()}")


if __name__ == "__main__":
    main()
