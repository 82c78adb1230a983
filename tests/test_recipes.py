"""Every shipped training recipe (configs/recipes/) gives the profiles it names: each
stage's profile variant hashes to the profile_sha256 its policy records, so
``benchmarks/train_chain.py`` retrains the chain it documents."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECIPES = sorted((ROOT / "configs" / "recipes").glob("*.toml"))
SCRIPT = ROOT / "benchmarks" / "train_chain.py"


def _check(recipe: Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, str(SCRIPT), "--recipe", str(recipe), "--check"]
    return subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT)


def test_the_repo_ships_a_recipe() -> None:
    assert RECIPES


@pytest.mark.parametrize("recipe", RECIPES, ids=lambda p: p.stem)
def test_a_shipped_recipe_gives_the_profiles_it_names(recipe: Path) -> None:
    done = _check(recipe)
    assert done.returncode == 0, done.stderr


def test_a_recipe_whose_profile_drifted_is_refused(tmp_path: Path) -> None:
    text = RECIPES[0].read_text(encoding="utf-8")
    drifted = tmp_path / "drifted.toml"
    drifted.write_text(text.replace("weight=5.0", "weight=6.0", 1), encoding="utf-8")
    done = _check(drifted)
    assert done.returncode == 2
    assert "its profile variant hashes to" in done.stderr
    assert "Traceback" not in done.stderr
    broken = tmp_path / "broken.toml"
    broken.write_text(text.replace("iterations = 475", "iterations = -1"), encoding="utf-8")
    done = _check(broken)
    assert done.returncode == 2
    assert "stage 1: iterations: expected a positive integer" in done.stderr
