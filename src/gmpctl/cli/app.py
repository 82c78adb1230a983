"""The ``gmpctl`` command: typer app, exit-code contract and error handling."""

from __future__ import annotations

import os
import sys
import traceback
from typing import Annotated

import typer

from gmpctl import __version__
from gmpctl.cli import artifacts_cmd, profiles_cmd, stages
from gmpctl.cli.output import emit_json, json_mode
from gmpctl.core.errors import GmpctlError, InputError

app = typer.Typer(
    name="gmpctl",
    help="Natural humanoid locomotion with a generative motion prior (GMP), end to end.",
    rich_markup_mode="rich",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gmpctl {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
    no_verify: Annotated[
        bool,
        typer.Option(
            "--no-verify",
            help="Read input artifacts without checking their files against the manifests "
            "(recorded in the outputs' provenance).",
        ),
    ] = False,
) -> None:
    """Retarget mocap, fit the motion prior and command encoder, train, evaluate and play."""
    if no_verify:
        from gmpctl.core.provenance import NO_VERIFY_ENV

        os.environ[NO_VERIFY_ENV] = "1"


stages.register(app)
app.add_typer(artifacts_cmd.app, name="artifacts")
app.add_typer(profiles_cmd.app, name="profiles")


def _fail(exc: BaseException, code: int, message: str) -> None:
    if json_mode():
        emit_json({"ok": False, "exit_code": code, "error": message, "type": type(exc).__name__})
    sys.stderr.write(f"error: {message}\n")
    sys.exit(code)


def main() -> None:
    """Entry point: map gmpctl's errors to the exit-code contract (0 ok, 2 bad input, 1 failure)."""
    try:
        app()
    except InputError as exc:
        _fail(exc, 2, str(exc))
    except GmpctlError as exc:
        _fail(exc, exc.exit_code, str(exc))
    except KeyboardInterrupt as exc:
        _fail(exc, 130, "interrupted")
    except Exception as exc:  # internal failure: keep the traceback for bug reports on demand
        if os.environ.get("GMPCTL_DEBUG"):
            traceback.print_exc()
        hint = "" if os.environ.get("GMPCTL_DEBUG") else " (set GMPCTL_DEBUG=1 for the traceback)"
        _fail(exc, 1, f"internal error: {type(exc).__name__}: {exc}{hint}")
