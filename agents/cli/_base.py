"""The ``predef`` command line: thin argument parsing; each subcommand calls a library function.

Subcommands register themselves in :data:`COMMANDS` through :func:`command`.

Conventions every subcommand gets from :func:`build_parser` and :func:`main`:

* Bad input is one line on stderr, ``predef CMD: error: ...`` naming the argument or
  setting, and exit status 2, never a traceback; it is found before anything runs: argparse
  types check each value (:mod:`agents.arguments`; bare ``type=int``/``float`` options named
  in :data:`agents.arguments.DEST_TYPES` get that checker), config arguments are
  loaded and validated, and the run directory is checked (below). A
  :class:`~predef_env.config.ConfigError` raised later is reported the same way.
* A command that writes a run directory declares ``--out`` with :func:`add_out` (or
  :func:`add_config_and_out`), which adds ``--overwrite``: an existing ``--out`` that holds
  files is refused unless ``--overwrite``; the library writes it through
  :func:`agents.outputs.run_directory` (filled under a temporary name, renamed when complete).
* Every run directory gets ``provenance.json`` (:mod:`agents.provenance`): :func:`main`
  records the words it was given, and the library's run-directory helper writes them with the
  resolved config, the git commit, the package versions and the times.
* ``--help`` shows each option's default (:class:`DefaultsHelpFormatter`); a closed stdout
  (``predef info | head``) ends quietly with status 141.
* Every command takes ``--quiet``: no progress bars (bars are also off when stderr is not a
  terminal; :mod:`agents.progress`).
* Ctrl-C ends with exit 130 and leaves no partial run directory.
* Faults that end a run (docs/reliability.md) are one line too, with their own status: a
  full disk 74 (``EX_IOERR``; :class:`agents.atomic.DiskFullError` or any ENOSPC), a
  database outage past ``--db-outage-limit`` 75 (``EX_TEMPFAIL``; an exception's
  ``exit_status``).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from predef_env.config import ConfigError

COMMANDS: dict[str, tuple[Callable[[argparse.ArgumentParser], None], Callable, str]] = {}


def command(name: str, help: str):
    """Decorator pairing an argument-adding function with the function that runs it."""

    def wrap(add_args):
        def register(run):
            COMMANDS[name] = (add_args, run, help)
            return run

        return register

    return wrap


def add_out(p: argparse.ArgumentParser, required: bool = True,
            help: str = "output folder (a new or empty one; see --overwrite)") -> None:
    """``--out`` (a run directory, checked before the command runs) and ``--overwrite``."""
    p.add_argument("--out", required=required, help=help)
    p.add_argument("--overwrite", action="store_true",
                   help="replace --out if it already holds files (only once the run completes)")
    p.set_defaults(_run_dir="out")


def add_db_outage_limit(p: argparse.ArgumentParser) -> None:
    """``--db-outage-limit SECONDS`` of the commands that work on a shared study (tune, sweep)."""
    from agents.cli.arguments import positive_float

    p.add_argument("--db-outage-limit", type=positive_float, default=None, metavar="SECONDS",
                   help="with --storage URL: ride out a database outage this long (default 600), "
                        "then stop with exit status 75, the point or trial resumable")


def add_config_and_out(p: argparse.ArgumentParser) -> None:
    """The two options every experiment subcommand takes: ``--config`` and ``--out``."""
    from agents.cli.arguments import run_config_arg

    p.add_argument("--config", required=True, type=run_config_arg,
                   help="run config: a YAML path or a shipped name (paper, tuned, dawson1994)")
    add_out(p)


def add_optional_config_and_out(p: argparse.ArgumentParser) -> None:
    """``--config`` (optional: a trained-model directory brings its own) and ``--out``."""
    from agents.cli.arguments import run_config_arg

    p.add_argument("--config", default=None, type=run_config_arg,
                   help="run config YAML or shipped name (default: a trained-model policy "
                        "directory's own resolved_config.yaml)")
    add_out(p)


def add_policy(p: argparse.ArgumentParser, flag: str = "--policy", many: bool = False,
               default: str | None = "analytic") -> None:
    """``--policy`` (``--policies`` with ``many``; required where ``default`` is None): policy
    specs, found while parsing, the names listed in the help
    (:func:`agents.policy.policy_help`); and ``--env ID``, the registered id a bare SB3 zip
    was trained on."""
    from agents.cli.arguments import env_id_arg, policy_arg
    from agents.policy import policy_help

    if many:
        p.add_argument(flag, nargs="+", required=True, type=policy_arg, metavar="SPEC",
                       help=f"policy specs: {policy_help()}")
    else:
        p.add_argument(flag, default=default, required=default is None, type=policy_arg,
                       metavar="SPEC", help=policy_help())
    p.add_argument("--env", dest="env_id", default=None, type=env_id_arg, metavar="ID",
                   help="registered id an SB3 .zip was trained on, then the environment "
                        "(default: --config's, or the policy's own)")


def add_batching(p: argparse.ArgumentParser) -> None:
    """``--batched`` / ``--per-episode`` (default: batched for trained-model directories)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--batched", dest="batched", action="store_const", const=True, default=None,
                   help="all episodes in one vector env, one batched predict per step")
    g.add_argument("--per-episode", dest="batched", action="store_const", const=False,
                   help="one episode at a time (the reference path)")



# --- CLI ---------------------------------------------------------------------------------------
def parse_kv(items: Sequence[str] | None, what: str) -> dict[str, Any]:
    """``KEY=VALUE`` items (``--env``, ``--set``) as a dict; values parsed as YAML."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"{what} must look like KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = yaml.safe_load(value)
    return out


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are the one line ``PROG: error: MESSAGE`` (exit 2).

    The usage text stays available through ``--help``; it is not repeated on every error.
    """

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """``--help`` shows each option's default, as argparse's ArgumentDefaultsHelpFormatter
    does, except where there is nothing to show (None, False, a flag) or the help text already
    says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("default" in text or default is None or default is False or default is argparse.SUPPRESS
                or action.option_strings == [] or isinstance(action, argparse._StoreConstAction)):
            return text
        if isinstance(default, (list, tuple)):
            default = " ".join(map(str, default))
        return f"{text} (default: {default})"


def _checked_types(p: argparse.ArgumentParser) -> None:
    """Give bare ``type=int``/``type=float`` options named in :data:`DEST_TYPES` that checker
    (``--seed``, ``--episodes``, ``--band``, ...), and add ``--quiet`` where a command lacks it."""
    from agents.cli.arguments import DEST_TYPES

    for action in p._actions:
        if action.type in (int, float) and action.dest in DEST_TYPES:
            action.type = DEST_TYPES[action.dest]
    if not any(a.dest == "quiet" for a in p._actions):
        p.add_argument("--quiet", action="store_true", help="no progress bars")


def build_parser() -> argparse.ArgumentParser:
    _load_subcommands()
    parser = CommandParser(
        prog="predef",
        description="Predefined-time tracking control of a quantized electromechanical system.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=CommandParser)
    parser.commands = {}  # name -> its parser (main reports leftovers through it)
    for name, (add_args, run, help_text) in COMMANDS.items():
        p = parser.commands[name] = sub.add_parser(name, help=help_text, description=help_text,
                                                   formatter_class=DefaultsHelpFormatter)
        add_args(p)
        _checked_types(p)
        p.set_defaults(_run=run)
    return parser


# The modules whose subcommands ``predef`` offers (each registers through :func:`command`).
SUBCOMMAND_MODULES = tuple(f"agents.cli.{name}" for name in (
    "info", "simulate", "evaluate", "montecarlo", "compare", "sweep_tj", "min_time", "bound",
    "train", "tune", "sweep", "report", "export"))


def _load_subcommands() -> None:
    """Import the modules of :data:`SUBCOMMAND_MODULES` (a missing one is an error)."""
    import importlib

    for module in SUBCOMMAND_MODULES:
        importlib.import_module(module)


def main(argv: list[str] | None = None) -> int:
    """Run ``predef ARGV``; returns the exit status (2: bad input, 130: interrupted, 141: the
    reader of stdout went away, as with ``predef info | head``).

    argparse exits with 2 itself on a bad value (SystemExit); called in-process, catch it.
    """
    try:
        return _main(argv)
    except BrokenPipeError:
        # stdout's reader closed it: end quietly, as a shell tool does (SIGPIPE's status);
        # point stdout at /dev/null so the interpreter's final flush does not fail again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


def _main(argv: list[str] | None) -> int:
    from agents.provenance import recorded_command

    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the subcommand, not by the top-level parser
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    from agents.outputs import check_run_dir
    from predef_env.config import ConfigError

    prog = f"predef {args.command}"
    try:
        run_dir = getattr(args, "_run_dir", None)
        if run_dir is not None and getattr(args, run_dir, None) is not None:
            check_run_dir(getattr(args, run_dir), getattr(args, "overwrite", False),
                          f"--{run_dir.replace('_', '-')}")
        with recorded_command(["predef", *words]):
            return int(args._run(args) or 0)
    except ConfigError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; no partial results were kept", file=sys.stderr)
        return 130
    except Exception as exc:  # a full disk (74), a database outage past its limit (75)
        from agents.atomic import DISK_FULL_EXIT

        status = _fault_status(exc)
        if status is None:
            raise
        said = _one_line(exc)
        if status == DISK_FULL_EXIT and not said.startswith("disk full"):  # a bare ENOSPC OSError
            said = f"disk full: {said}"
        print(f"{prog}: error: {said}", file=sys.stderr)
        return status


def _fault_status(exc: BaseException) -> int | None:
    """The exit status of a fault that ends a run with one line (docs/reliability.md), or None."""
    from agents.atomic import DISK_FULL_EXIT, is_disk_full

    status = getattr(exc, "exit_status", None)
    if isinstance(status, int):
        return status
    return DISK_FULL_EXIT if is_disk_full(exc) else None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
