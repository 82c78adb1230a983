"""The `eval` and `play` flags and their `--config` settings models agree on every default
(the model decides when a flag is not given; the flag's default is what --help shows)."""

from __future__ import annotations

import inspect
from typing import Any

import pytest

from gmpctl.cli.eval_cmd import eval_
from gmpctl.cli.play_cmd import play
from gmpctl.evaluate import EvalSettings
from gmpctl.play import PlaySettings


@pytest.mark.parametrize(("command", "model"), [(eval_, EvalSettings), (play, PlaySettings)])
def test_flag_defaults_equal_the_settings_defaults(command: Any, model: Any) -> None:
    params = inspect.signature(command).parameters
    for name, field in model.model_fields.items():
        assert name in params, name
        assert params[name].default == field.default, name
