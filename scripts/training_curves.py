"""Plot the training histories of policy artifacts side by side (the README's figure).

    python scripts/training_curves.py --store artifacts policy:unitree_g1-gmp policy:unitree_g1-none

Writes docs/images/train_curves.png: mean episode length (s) and the linear-velocity
tracking reward per policy step against environment steps, one line per policy, and
prints, per policy, the first and last checkpoint's figures and the environment steps at
which the mean episode length first reached 5, 10 and 15 s. With ``--chain`` each policy's
warm starts (``train --init-from``) are followed back and the whole chain is drawn as one
line, env steps counted from the first run's start, a dotted line where each run began.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from gmpctl.core.store import ArtifactStore

OUT = Path(__file__).resolve().parents[1] / "docs" / "images" / "train_curves.png"
KEYS = (
    "episode_length_s",
    "reward.lin_vel_tracking",
    "tracking.lin_vel_error",
    "reward.joint_pos",
)


def _variant(task: dict) -> str:
    """The run's guidance, with its anchor mode and ablations (from the recorded task)."""
    guidance = task.get("guidance", "?")
    parts = [guidance]
    if guidance == "gmp":
        parts.append(f"anchor {task.get('anchor', 'reset')}")
        parts += [f"no {t}" for t in ("r_dof", "r_keypos", "gait") if task.get(t) is False]
    return ", ".join(parts)


def _chain(store: ArtifactStore, art):  # type: ignore[no-untyped-def]
    """The policy and, through its warm starts (``--init-from``: a policy input), the
    policies it grew from, oldest first, each with the env steps trained before it."""
    chain = [art]
    while True:
        parents = [i for i in chain[0].manifest.inputs if i.kind == "policy"]
        parent = store.by_id(parents[0].id) if parents else None
        if parent is None:
            break
        chain.insert(0, parent)
    out, offset = [], 0.0
    for a in chain:
        out.append((a, offset))
        offset += float(a.manifest.metrics["history"][-1]["env_steps"])
    return out


def _history(store: ArtifactStore, art, chain: bool):  # type: ignore[no-untyped-def]
    """The training records of ``art`` (with ``chain``: of its whole warm-start chain, env
    steps counted from the first run's start) and the env steps where each run began."""
    links = _chain(store, art) if chain else [(art, 0.0)]
    hist, starts = [], []
    for a, offset in links:
        starts.append(offset)
        hist += [{**h, "env_steps": h["env_steps"] + offset} for h in a.manifest.metrics["history"]]
    return hist, starts[1:]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--store", default="artifacts")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument(
        "--chain",
        action="store_true",
        help="Follow each policy's warm starts (--init-from) back and plot the whole chain.",
    )
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    titles = (
        "mean episode length (s)",
        "lin. velocity tracking reward / step",
        "lin. velocity error (m/s)",
        "joint-angle guidance reward / step",
    )
    for ref in args.refs:
        art = store.resolve(ref, "policy")
        hist, starts = _history(store, art, args.chain)
        steps = [h["env_steps"] / 1e6 for h in hist]
        label = f"{_variant(art.manifest.config.get('task', {}))} ({art.ref})"
        for ax, key in zip(axes, KEYS, strict=True):
            ax.plot(steps, [h.get(key, float("nan")) for h in hist], label=label)
            for start in starts:  # where a warm start began a new run (new settings)
                ax.axvline(start / 1e6, color="grey", linestyle=":", linewidth=0.8)
        reached = {
            f"{s} s": next((h["env_steps"] for h in hist if h["episode_length_s"] >= s), None)
            for s in (5, 10, 15)
        }
        first, last = hist[0], hist[-1]
        print(
            json.dumps(
                {
                    "ref": art.ref,
                    "guidance": art.manifest.metrics["guidance"],
                    "iterations": art.manifest.metrics["iterations"],
                    "env_steps": last["env_steps"],
                    "warm_starts_at": starts,
                    "wall_minutes": round(last["wall_s"] / 60, 1),
                    "first": {k: first.get(k) for k in KEYS},
                    "last": {k: last.get(k) for k in KEYS},
                    "env_steps_when_episode_length_reached": reached,
                }
            )
        )
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("environment steps (millions)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
