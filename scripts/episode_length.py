"""How fast training runs learn to stay up: rsl-rl's mean episode length (steps) and the
share of steps the positive-reward clip zeroed, averaged over the iterations just before
the given ones, read from each run's ``rsl_rl.log``.

Usage::

    python scripts/episode_length.py RUN_DIR_OR_LOG [...] [--at 100,200] [--window 10]
        [--scalar /reward/single_stance ...]

A run directory is searched for ``rank0/rsl_rl.log``; a directory without one (a policy
artifact, e.g. an imported bundle) is read from its ``tensorboard`` event files instead.
``--scalar TAG`` adds the mean of another logged scalar (a reward term, a curriculum
value) over the same window, from the log's ``TAG: value`` lines or the TensorBoard tag of
that name. Prints one JSON object per run. Resumed runs log some iterations twice; the
later entry wins.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from statistics import fmean

from gmpctl.core.errors import InputError, run_script

ITERATION = re.compile(r"Learning iteration (\d+)/")
LENGTH = re.compile(r"Mean episode length:\s*([-\d.]+)")
CLIPPED = re.compile(r"/reward/clipped_fraction:\s*([-\d.]+)")


def parse(log: Path, scalars: tuple[str, ...] = ()) -> dict[int, dict[str, float]]:
    """Per iteration: ``length`` and ``clipped`` (where logged), and each of ``scalars``."""
    rows: dict[int, dict[str, float]] = {}
    current: int | None = None
    extra = {tag: re.compile(rf"^\s*{re.escape(tag)}:\s*([-\d.eE+]+)\s*$") for tag in scalars}
    for line in log.read_text(errors="replace").splitlines():
        if m := ITERATION.search(line):
            current = int(m.group(1))
            rows[current] = {}
        elif current is not None and (m := LENGTH.search(line)):
            rows[current]["length"] = float(m.group(1))
        elif current is not None and (m := CLIPPED.search(line)):
            rows[current]["clipped"] = float(m.group(1))
        elif current is not None:
            for tag, pattern in extra.items():
                if m := pattern.match(line):
                    rows[current][tag] = float(m.group(1))
    return rows


def parse_tensorboard(folder: Path, scalars: tuple[str, ...] = ()) -> dict[int, dict[str, float]]:
    """The same from TensorBoard event files (``Train/mean_episode_length``,
    ``/reward/clipped_fraction``, ``scalars``), in the order the files were written."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    rows: dict[int, dict[str, float]] = {}
    tags = {"Train/mean_episode_length": "length", "/reward/clipped_fraction": "clipped"}
    tags |= {tag: tag for tag in scalars}
    for f in sorted(folder.rglob("events.out.tfevents.*"), key=lambda p: p.name):
        acc = EventAccumulator(str(f))
        acc.Reload()
        for tag, key in tags.items():
            if tag in acc.Tags()["scalars"]:
                for e in acc.Scalars(tag):
                    rows.setdefault(e.step, {})[key] = float(e.value)
    return rows


def summary(
    rows: dict[int, dict[str, float]], at: int, window: int, scalars: tuple[str, ...] = ()
) -> dict[str, float] | None:
    """Means over iterations ``at - window + 1 .. at`` (None if none of them was logged)."""
    picked = [rows[i] for i in range(at - window + 1, at + 1) if i in rows]
    if not picked:
        return None
    out: dict[str, float] = {"iterations": len(picked)}
    for key in ("length", "clipped", *scalars):
        values = [r[key] for r in picked if key in r]
        if values:
            out[key] = round(fmean(values), 1 if key == "length" else 4)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--at", default="100,200", help="comma-separated iterations")
    parser.add_argument("--window", type=int, default=10)
    parser.add_argument("--scalar", action="append", default=[], help="another logged tag")
    args = parser.parse_args()
    scalars = tuple(args.scalar)
    for run in args.runs:
        log = run / "rank0" / "rsl_rl.log" if run.is_dir() else run
        if log.is_file():
            rows = parse(log, scalars)
        elif run.is_dir() and any(run.rglob("events.out.tfevents.*")):
            rows = parse_tensorboard(run, scalars)
        else:
            raise InputError(f"{run}: no rsl_rl.log and no TensorBoard events")
        at = [int(x) for x in args.at.split(",") if x]
        result = {str(i): summary(rows, i, args.window, scalars) for i in at}
        print(json.dumps({"run": str(run), "last": max(rows, default=None), **result}))


if __name__ == "__main__":
    run_script(main)
