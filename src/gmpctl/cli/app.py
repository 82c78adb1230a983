"""The ``gmpctl`` command: typer app, exit-code contract and error handling."""

from __future__ import annotations

import errno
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
    progress: Annotated[
        str | None,
        typer.Option(
            "--progress",
            help="Progress of the training stages on stderr: auto (a bar on a terminal, "
            "nothing otherwise), bar, plain (one line per checkpoint/epoch: logs, CI) or off. "
            "Default: $GMPCTL_PROGRESS or auto.",
        ),
    ] = None,
) -> None:
    """Retarget mocap, fit the motion prior and command encoder, train, evaluate and play."""
    if progress is not None:
        from gmpctl.cli.progress import MODES, PROGRESS_ENV

        if progress not in MODES:
            raise InputError(f"--progress {progress!r}: expected one of {', '.join(MODES)}")
        os.environ[PROGRESS_ENV] = progress
    if no_verify:
        from gmpctl.core.provenance import NO_VERIFY_ENV

        os.environ[NO_VERIFY_ENV] = "1"


stages.register(app)
app.add_typer(artifacts_cmd.app, name="artifacts")
app.add_typer(profiles_cmd.app, name="profiles")


def _fail(exc: BaseException, code: int, message: str) -> None:
    if json_mode() or "--json" in sys.argv[1:]:  # also before the command parsed its options
        emit_json({"ok": False, "exit_code": code, "error": message, "type": type(exc).__name__})
    sys.stderr.write(f"error: {message}\n")
    sys.exit(code)


def _validation_error(exc: Exception) -> bool:
    return type(exc).__name__ == "ValidationError" and type(exc).__module__.startswith("pydantic")


def _validation_message(exc: Exception) -> str:
    """The first refused value of a pydantic ``ValidationError``, in one line."""
    err = exc.errors()[0]  # type: ignore[attr-defined]
    field = ".".join(str(p) for p in err.get("loc", ())) or "(value)"
    return f"{exc.title}: field {field}: {err.get('msg', 'invalid')}"  # type: ignore[attr-defined]


_ENVIRONMENT = {
    errno.ENOSPC: "no space left on the device (disk full)",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
}


def _environment_error(exc: Exception) -> str | None:
    """A plain sentence for a failure of the user's environment (disk full, read-only or
    forbidden path), naming the path; None for anything else."""
    if not isinstance(exc, OSError) or exc.errno not in _ENVIRONMENT:
        return None
    where = exc.filename or f"into the store {_store_path()}"
    return f"cannot write {where}: {_ENVIRONMENT[exc.errno]}; nothing was committed"


def _store_path() -> str:
    args = sys.argv[1:]
    for i, arg in enumerate(args):
        if arg == "--store" and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith("--store="):
            return arg.split("=", 1)[1]
    return os.environ.get("GMPCTL_STORE", "artifacts")


def _usage_error(exc: Exception) -> bool:
    """Whether ``exc`` is a command-line usage error raised by typer's (vendored) click:
    those carry exit code 2 and a ``format_message``."""
    return getattr(exc, "exit_code", None) == 2 and callable(getattr(exc, "format_message", None))


def main() -> None:
    """Entry point: map gmpctl's errors to the exit-code contract (0 ok, 2 bad input, 1 failure)."""
    try:
        code = app(standalone_mode=False)
    except typer.Abort as exc:
        _fail(exc, 130, "interrupted")
    except InputError as exc:
        _fail(exc, 2, str(exc))
    except GmpctlError as exc:
        _fail(exc, exc.exit_code, str(exc))
    except KeyboardInterrupt as exc:
        _fail(exc, 130, "interrupted")
    except Exception as exc:  # internal failure: keep the traceback for bug reports on demand
        if _validation_error(exc):  # a value a settings model refused (pydantic)
            _fail(exc, 2, _validation_message(exc))
        environment = _environment_error(exc)
        if environment:
            _fail(exc, 1, environment)
        if _usage_error(exc):  # a bad option or value, an unknown command (typer's click)
            ctx = getattr(exc, "ctx", None)
            where = ctx.command_path if ctx is not None else "gmpctl"
            message = " ".join(exc.format_message().split())  # type: ignore[attr-defined]
            if not message and ctx is not None:  # a group called without a command
                sys.stderr.write(ctx.get_help() + "\n")
                sys.exit(2)
            _fail(exc, 2, f"{where}: {message} (see {where} --help)")
        if os.environ.get("GMPCTL_DEBUG"):
            traceback.print_exc()
        hint = "" if os.environ.get("GMPCTL_DEBUG") else " (set GMPCTL_DEBUG=1 for the traceback)"
        _fail(exc, 1, f"internal error: {type(exc).__name__}: {exc}{hint}")
    else:
        sys.exit(code if isinstance(code, int) else 0)
