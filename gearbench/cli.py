"""The ``gearbench`` command (also ``python -m gearbench``).

Each subsystem defines its sub-commands in its own ``cli`` module (``register(subparsers)`` adds parsers
whose ``func`` default is called with the parsed arguments).  This module names them in
:data:`COMMANDS` and imports only the module of the command being run, so ``gearbench --help`` loads no
numerical library; a command whose optional dependency is missing stays listed and says which extra
to install.  Errors are reported in one line (``--traceback`` shows the traceback), see :func:`main`.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import os
import sys

DESCRIPTION = """\
Vibration-based detection of cracks in spur-gear teeth: a physics simulator of cracked gears (mesh
stiffness by the potential energy method, 6/8/12-DOF dynamic models), signal features, a benchmark of
crack detectors and depth estimators, a maintenance environment, and the seed thesis's results
reproduced.  Run `gearbench COMMAND --help` for the options of a command."""

EPILOG = """\
exit status: 0 success, 1 error of the environment (a file or folder, a missing optional package, an
unexpected failure), 2 invalid input (arguments, configuration values), 130 interrupted (Ctrl-C).

examples:
  gearbench run quick                           the embedded default benchmark (results in the cache folder)
  gearbench reproduce all --out docs/reproduce  the seed's results (figures, tables, summaries)
  gearbench stiffness --cases 1,10,20 --plot results/km.png"""

#: command -> (module that registers it, one-line help shown by ``gearbench --help``)
COMMANDS = {
    "stiffness": ("gearbench.stiffness.cli", "time-varying mesh stiffness of a crack case series"),
    "method3": ("gearbench.stiffness.cli", "figure of the thickness-reduction methods (Paper III)"),
    "simulate": ("gearbench.dynamics.cli", "simulate crack cases and write signals / plots"),
    "modal": ("gearbench.dynamics.cli", "eigenfrequencies and FRF at given mesh stiffnesses"),
    "campbell": ("gearbench.dynamics.cli", "Campbell diagram of the 12-DOF model"),
    "features": ("gearbench.recordings.cli", "condition indicators of simulated or stored signals"),
    "dataset": ("gearbench.bench.cli", "build or check a declared dataset"),
    "run": ("gearbench.bench.cli", "run a benchmark config and print the leaderboard"),
    "leaderboard": ("gearbench.bench.cli", "render stored results to Markdown, HTML and PNG"),
    "policy": ("gearbench.envs.cli", "maintenance policies on gearbench/GearInspection-v0"),
    "reproduce": ("gearbench.reproduce.cli", "reproduce the seed thesis's main results"),
    "score": ("gearbench.recordings.cli", "score your own recordings (a recording-set file)"),
}

#: optional package (top-level import name) -> the extra of pyproject.toml that installs it
EXTRAS = {"gymnasium": "env", "stable_baselines3": "rl", "sb3_contrib": "rl", "torch": "deep",
          "dask": "bench", "distributed": "bench"}

#: options of the ``gearbench`` command itself, accepted before or after the sub-command
GLOBAL_FLAGS = ("-v", "--verbose", "-vv", "--debug", "--traceback")

log = logging.getLogger("gearbench.cli")


class MissingDependency(Exception):
    """A command needs an optional package that is not installed."""

    def __init__(self, package: str):
        self.package = package
        extra = EXTRAS.get(package)
        hint = f"pip install 'gearbench[{extra}]'" if extra else f"pip install {package}"
        super().__init__(f"needs the optional package {package!r}, which is not installed: {hint}")


def _missing(exc: ModuleNotFoundError) -> MissingDependency | None:
    """The missing third-party package behind ``exc`` (None if it is a module of gearbench itself)."""
    name = (exc.name or "").partition(".")[0]
    return None if not name or name in ("gearbench", "baselines") else MissingDependency(name)


def _version() -> str:
    from . import __version__
    return f"gearbench {__version__}"


def build_parser(load=None) -> argparse.ArgumentParser:
    """The argument parser, with the real parsers of the commands in ``load`` (default: every command).

    Only the modules of those commands are imported (:func:`main` loads just the one it runs).  The other
    commands get a placeholder parser that only carries their help line.  A command whose module fails to
    import for want of an optional package gets a parser whose function raises :class:`MissingDependency`.
    """
    parser = argparse.ArgumentParser(prog="gearbench", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    parser.add_argument("-v", "--verbose", action="store_true", help="progress messages of gearbench (INFO); quiet "
                        "by default: warnings and errors only")
    parser.add_argument("-vv", "--debug", action="store_true", help="debug messages of gearbench (DEBUG)")
    parser.add_argument("--traceback", action="store_true", help="on an error, show the whole traceback, "
                        "not just one line")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    wanted = list(COMMANDS) if load is None else [c for c in load if c in COMMANDS]
    missing = {}
    for module in dict.fromkeys(COMMANDS[c][0] for c in wanted):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if _missing(exc) is None:
                raise
            log.debug("commands of %s unavailable: %s", module, exc)
            missing.update({c: _missing(exc) for c, (m, _) in COMMANDS.items() if m == module})
        else:
            log.debug("commands %s from %s", [c for c, (m, _) in COMMANDS.items() if m == module], module)
            mod.register(sub)
    for name, (_module, help_) in COMMANDS.items():
        if name not in sub.choices:
            # a command lacking an optional package still answers --help, saying what to install
            p = sub.add_parser(name, help=help_, add_help=name in missing,
                               description=f"{help_}; {missing[name]}" if name in missing else help_)
            p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            if name in missing:
                p.set_defaults(func=_raiser(missing[name]))
    return parser


def _raiser(exc: Exception):
    def func(args):
        raise exc
    return func


def _split(argv: list[str]) -> tuple[str | None, list[str], set[str]]:
    """(command, argv without the global flags, the global flags given)."""
    flags = {a for a in argv if a in GLOBAL_FLAGS}
    rest = [a for a in argv if a not in GLOBAL_FLAGS]
    command = next((a for a in rest if not a.startswith("-")), None)
    return command, rest, flags


def describe(exc: BaseException) -> tuple[str, int]:
    """One line for ``exc`` and the exit status (see :data:`EPILOG`)."""
    if isinstance(exc, (ValueError, TypeError)):
        return str(exc), 2
    if isinstance(exc, MissingDependency):
        return str(exc), 1
    if isinstance(exc, ModuleNotFoundError) and _missing(exc) is not None:
        return str(_missing(exc)), 1
    if isinstance(exc, OSError) and exc.filename is not None:
        path = os.fspath(exc.filename)
        reason = exc.strerror or str(exc)
        if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS) and not os.path.exists(path):
            folder = os.path.dirname(os.path.abspath(path))
            return f"cannot write into folder {folder!r}: {reason} (creating {os.path.basename(path)!r})", 1
        if isinstance(exc, FileExistsError) and os.path.isfile(path):
            return f"{path!r} is a file, not a folder", 1
        if exc.filename2 is not None:                 # a rename: the target is the path the user named
            return f"cannot write {os.fspath(exc.filename2)!r}: {reason}", 1
        return f"{reason}: {path!r}", 1
    if isinstance(exc, OSError):
        return f"{exc.strerror or exc}", 1
    return f"unexpected {type(exc).__name__}: {exc} (run with --traceback to see where)", 1


def main(argv=None) -> int:
    """Run ``gearbench`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status.

    Errors are one line on stderr, ``gearbench COMMAND: error: ...``: invalid input (ValueError,
    TypeError) exits 2; file and folder errors (naming the path), a missing optional package (naming
    the extra to install) and unexpected failures exit 1; Ctrl-C exits 130.  ``--traceback`` prints the
    traceback too; ``-v`` shows progress messages (INFO), ``-vv`` debug messages; by default only
    warnings and errors.
    """
    argv = sys.argv[1:] if argv is None else [os.fspath(a) for a in argv]
    command, rest, flags = _split(argv)
    show_traceback = "--traceback" in flags
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    level = (logging.DEBUG if flags & {"-vv", "--debug"} else logging.INFO if flags & {"-v", "--verbose"}
             else logging.WARNING)
    logging.getLogger("gearbench").setLevel(level)
    where = f"gearbench {command}" if command in COMMANDS else "gearbench"
    try:
        parser = build_parser([command] if command in COMMANDS else [])
        args = parser.parse_args(rest)
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:
        if show_traceback:
            import traceback
            traceback.print_exception(exc)
        print(f"{where}: interrupted", file=sys.stderr)
        # CPython marks a KeyboardInterrupt raised inside exec() of a string (namedtuple and dataclass
        # creation do that during imports) as unhandled, even when caught, and then ends the process by
        # SIGINT instead of returning this status; evaluating a string resets that mark.
        exec("pass")
        return 130
    except Exception as exc:
        if show_traceback:
            import traceback
            traceback.print_exception(exc)
        message, status = describe(exc)
        print(f"{where}: error: {message}", file=sys.stderr)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
