"""The ``cablekit`` command line: a thin shell (parse -> load -> call -> write -> exit code).

Commands live in submodules of this package, each with a ``register(app)`` function; the
modules listed in :data:`COMMAND_MODULES` that exist are registered. Heavy imports happen
inside the commands, so ``cablekit --help`` stays fast.

Exit codes: 0 success, 1 a user error or a failed check (a clear one-line message on
stderr, no traceback unless ``--debug``), 2 a usage error.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import typer


def _exception_classes():
    """Click's exception classes, wherever this typer version keeps them."""
    exits, aborts, clicks = [], [], []
    for mod in ("typer.exceptions", "typer._click.exceptions", "click.exceptions"):
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        exits += [m.Exit] if hasattr(m, "Exit") else []
        aborts += [m.Abort] if hasattr(m, "Abort") else []
        clicks += [m.ClickException] if hasattr(m, "ClickException") else []
    return tuple(exits), tuple(aborts), tuple(clicks)


_EXIT, _ABORT, _CLICK = _exception_classes()

CLI_NAMES = {
    "step": "--step",
    "points": "--points",
    "positions": "--positions",
    "bounds": "--bounds",
    "rate": "--rate",
    "dt": "--dt",
    "duration": "--duration",
    "max_frames": "--frames",
    "n_samples": "--samples",
    "trials": "--trials",
    "scheduler": "--scheduler",
    "workers": "--workers",
    "segment_time": "--segment-time",
    "task_step": "--task-step",
    "task_box": "--task-box",
    "gamma": "--gamma",
    "wrench_box": "--wrench-box",
    "wrench_vertices": "--wrench-vertices",
    "gravity": "--no-gravity",
    "cable_model": "--cable-model",
    "sag_solve": "--sag-solve",
    "check_interference": "--interference",
}
"""Library keywords and the CLI options that set them: errors name what the user typed."""

VARIADIC_OPTIONS = {"--motor-angles": None, "--step": ("workspace",)}
"""Options that take a variable number of numbers (``--motor-angles A B C D``), and the
commands where they do (None: every command)."""

COMMAND_MODULES = (
    "core",
    "workspace",
    "trajectory",
    "simulate",
    "view",
    "reproduce",
    "design",
    "interop",
    "calibrate",
)

app = typer.Typer(
    name="cablekit",
    help="Cable-driven parallel robots: kinematics, statics, workspace, motion, simulation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks of errors."),
) -> None:
    """cablekit: kinetostatics, workspace, motion and elastic simulation of CDPRs."""


_registered = False


def _register_all() -> None:
    global _registered
    if _registered:
        return
    for name in COMMAND_MODULES:
        full = f"{__name__}.{name}"
        if importlib.util.find_spec(full) is None:
            continue
        importlib.import_module(full).register(app)
    _registered = True


def _flags_without_metavar(command) -> None:
    """Show boolean flags in the help as they are typed (``--json``), not as ``--json <bool>``
    (a value they do not take), in every command and subcommand."""
    ctx = typer.Context(command, help_option_names=["-h", "--help"])
    help_option = command.get_help_option(ctx)  # built once per command, then reused
    for p in [*command.params, *([help_option] if help_option is not None else [])]:
        if getattr(p, "is_flag", False) and p.metavar is None:
            p.metavar = ""
    for sub in getattr(command, "commands", {}).values():
        _flags_without_metavar(sub)


def _command():
    """The click command of :data:`app`, built once per :func:`main` call."""
    cmd = typer.main.get_command(app)
    _flags_without_metavar(cmd)
    return cmd


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _join_variadic(argv: list[str]) -> list[str]:
    """Turn ``--opt 1 -2 3`` into ``--opt=1,-2,3`` for :data:`VARIADIC_OPTIONS`.

    The option parser cannot take a variable count of values (negative ones look like
    options), so the values are joined before parsing and split by the command.
    """
    out: list[str] = []
    command = next((t for t in argv if not t.startswith("-")), None)
    i = 0
    while i < len(argv):
        tok = argv[i]
        where = VARIADIC_OPTIONS.get(tok, ())
        if tok in VARIADIC_OPTIONS and (where is None or command in where):
            j = i + 1
            vals = []
            while j < len(argv) and _is_number(argv[j]):
                vals.append(argv[j])
                j += 1
            out.append(f"{tok}={','.join(vals)}")
            i = j
        else:
            out.append(tok)
            i += 1
    return out


def parse_numbers(text: str, option: str) -> list[float]:
    """Split a comma-separated list of numbers given to a variadic option."""
    from ..errors import InputError

    parts = [p for p in text.replace(" ", ",").split(",") if p]
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{option}: expected numbers, got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    User errors (:class:`cablekit.CablekitError`, bad files) print one line to stderr and
    return 1; ``--debug`` re-raises them with their traceback.
    """
    from ..budget import argument_names
    from ..errors import CablekitError

    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        # A bare `cablekit` asks what it can do: the help, and success.
        argv = ["--help"]
    debug = "--debug" in argv
    argv = _join_variadic(argv)
    if argv[:2] == ["calibrate", "plan"]:
        # `calibrate ROBOT LOG` takes positional arguments, so its planning subcommand is
        # a command of its own under the name users type.
        argv = ["calibrate-plan", *argv[2:]]
    _register_all()
    from ..compile_notice import compile_notice

    try:
        # The first run of a new installation compiles kernels for seconds: say so.
        with argument_names(**CLI_NAMES), compile_notice():
            result = _command().main(args=argv, prog_name="cablekit", standalone_mode=False)
    except _EXIT as exc:
        return int(getattr(exc, "exit_code", 0) or 0)
    except _ABORT:
        print("aborted", file=sys.stderr)
        return 130
    except _CLICK as exc:
        exc.show(file=sys.stderr)
        return 2
    except (CablekitError, OSError) as exc:
        if debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return int(result or 0) if isinstance(result, int) else 0


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
