"""A second robot through the whole pipeline: the Unitree H1, from BVH to an evaluated
policy, with no G1 anywhere in its lineage (each stage takes its robot from its input);
and an H1 reference fed to a G1 environment is refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.store import ArtifactStore
from helpers import gmpctl, one_json

REPO = Path(__file__).resolve().parents[1]
CLIPS = [str(REPO / "data" / "mocap" / c) for c in ("cmu_daz_07_03.bvh", "cmu_daz_16_15.bvh")]


def _run(store: Path, *args: str) -> dict:
    res = gmpctl(*args, "--json", store=store, env={"OMP_NUM_THREADS": "1"}, timeout=600)
    assert res.returncode == 0, res.stderr
    return one_json(res.stdout)


@pytest.fixture(scope="module")
def h1_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    store = tmp_path_factory.mktemp("h1") / "store"
    assert _run(store, "retarget", *CLIPS, "--profile", "unitree_h1", "--workers", "1")["ref"] == (
        "motion:unitree_h1@v1"
    )
    _run(store, "fit-prior", "--epochs", "2", "--holdout", "*16_15*", "--threads", "1")
    _run(store, "fit-command", "--iterations", "4", "--threads", "1")
    _run(store, "train", "--max-iterations", "2", "--num-envs", "8", "--threads", "1")
    return store


def test_h1_runs_from_bvh_to_an_evaluated_policy_without_a_g1(h1_store: Path) -> None:
    played = _run(
        h1_store,
        "play",
        "policy:unitree_h1-gmp",
        "--command",
        "0.5",
        "--seconds",
        "1",
        "--mcap",
        str(h1_store.parent / "rollout.mcap"),
    )
    assert played["frames"] > 0 and (h1_store.parent / "rollout.mcap").stat().st_size > 0
    evaluated = _run(h1_store, "eval", "policy:unitree_h1-gmp")
    assert evaluated["reference"] == "motion:unitree_h1@v1"
    assert evaluated["figures"]["MELV"] is not None
    store = ArtifactStore(h1_store)
    kinds = {a.manifest.kind for a in store.artifacts()}
    assert kinds == {"motion", "prior", "command", "policy", "rollout", "eval"}
    for art in store.artifacts():  # every manifest and every input names the H1 only
        text = json.dumps(art.manifest.model_dump(mode="json"))
        assert "unitree_g1" not in text, art.ref
        assert "unitree_h1" in text, art.ref


def test_an_h1_reference_in_a_g1_environment_is_refused(h1_store: Path) -> None:
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.config import TaskConfig
    from gmpctl.locomotion.env import LocomotionEnv
    from gmpctl.locomotion.reference import reference_from_artifact

    store = ArtifactStore(h1_store)
    reference = reference_from_artifact(store, store.resolve("command:unitree_h1"), 2)
    with pytest.raises(InputError) as err:
        LocomotionEnv(
            load_robot_profile("unitree_g1"), TaskConfig(), num_envs=2, seed=0, reference=reference
        )
    message = str(err.value)
    assert "\n" not in message and "unitree_h1" in message and "unitree_g1" in message
