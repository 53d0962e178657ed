"""Argument types of the ``predef`` command line: every value is checked while parsing.

Each function here is an argparse ``type=``: it returns the parsed value or raises
``argparse.ArgumentTypeError`` with a message naming the allowed range, which
:func:`agents.cli.main` prints as the one line ``predef CMD: error: argument --X: ...``
(exit 2) before anything runs. Config arguments (:func:`run_config_arg`,
:func:`controller_config_arg`, :func:`train_config_arg`) load and validate the file, so a
malformed YAML or a bad setting is reported the same way.

:data:`DEST_TYPES` is the table :func:`agents.cli.build_parser` applies to options declared
with a bare ``type=int`` or ``type=float``, by destination name (``--seed`` -> seed >= 0,
``--episodes`` -> >= 1, ``--band`` -> > 0, ...). A command that passes its own checker
keeps it.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from predef_env.config import ConfigError

__all__ = ["positive_int", "nonnegative_int", "seed_int", "positive_float", "nonnegative_float",
           "finite_float", "finite_int", "fraction", "existing_file", "run_config_arg",
           "controller_config_arg", "train_config_arg", "policy_arg", "env_id_arg", "DEST_TYPES"]


def _fail(msg: str) -> None:
    raise argparse.ArgumentTypeError(msg)


def _typed(fn: Callable[[str], Any], name: str) -> Callable[[str], Any]:
    fn.__name__ = name  # argparse names the type in some messages
    return fn


def _int(text: str, what: str) -> int:
    try:
        return int(str(text).strip())
    except ValueError:
        _fail(f"must be {what}, got {text!r}")


def _float(text: str, what: str) -> float:
    try:
        v = float(str(text).strip())
    except ValueError:
        _fail(f"must be {what}, got {text!r}")
    if not math.isfinite(v):
        _fail(f"must be {what} (finite), got {text!r}")
    return v


def finite_int(text: str) -> int:
    """Any integer."""
    return _int(text, "an integer")


def finite_float(text: str) -> float:
    """Any finite number."""
    return _float(text, "a number")


def _bounded(name: str, parse: Callable[[str, str], Any], what: str,
             ok: Callable[[Any], bool]) -> Callable[[str], Any]:
    """The argparse type ``name``: ``parse(text)`` that must satisfy ``ok``, else "must be ``what``"."""

    def check(text: str) -> Any:
        v = parse(text, what)
        if not ok(v):
            _fail(f"must be {what}, got {text!r}")
        return v

    check.__name__ = check.__qualname__ = name
    check.__doc__ = what[0].upper() + what[1:] + "."
    return check


positive_int = _bounded("positive_int", _int, "an integer >= 1", lambda v: v >= 1)
nonnegative_int = _bounded("nonnegative_int", _int, "an integer >= 0", lambda v: v >= 0)
# numpy's SeedSequence and SB3 take seeds in [0, 2**32)
seed_int = _bounded("seed_int", _int, "an integer seed in [0, 2**32)", lambda v: 0 <= v < 2**32)
positive_float = _bounded("positive_float", _float, "a number > 0", lambda v: v > 0)
nonnegative_float = _bounded("nonnegative_float", _float, "a number >= 0", lambda v: v >= 0)
fraction = _bounded("fraction", _float, "a number in [0, 1]", lambda v: 0.0 <= v <= 1.0)


def existing_file(text: str) -> str:
    """A path to an existing file (returned as given)."""
    p = Path(text)
    if not p.exists():
        _fail(f"file not found: {text!r}")
    if not p.is_file():
        _fail(f"{text!r} is not a file")
    return text


def _config(text: str, load: Callable[[Any], Any]) -> str:
    try:
        load(text)
    except ConfigError as exc:
        _fail(str(exc))
    return text


def run_config_arg(text: str) -> str:
    """A run config (path or shipped name), loaded and validated: env and controller."""

    def load(t: str) -> None:
        from agents.run_config import load_run_config, make_controller, make_env

        cfg = load_run_config(t)
        make_controller(cfg, make_env(cfg))

    return _config(text, load)


def _yaml_config_arg(kind: str, doc: str) -> Callable[[str], str]:
    """The argparse type of a ``kind`` config (path or shipped name): found and parsed."""

    def check(text: str) -> str:
        from agents.paths import resolve_config
        from predef_env.config import load_yaml

        return _config(text, lambda t: load_yaml(resolve_config(t, kind, what=f"{kind} config")))

    check.__name__ = check.__qualname__ = f"{kind}_config_arg"
    check.__doc__ = doc
    return check


def policy_arg(text: str) -> str:
    """A policy spec (:func:`agents.policy.resolve_policy`: a name, a YAML, a model folder or
    zip), found; the model itself is loaded when the command runs."""
    from agents.policy import resolve_policy

    return _config(text, resolve_policy)


def env_id_arg(text: str) -> str:
    """A registered predef_env id (``predef_env/QuantizedElectromechRL-v0``)."""
    import gymnasium as gym

    import predef_env  # noqa: F401  (registers the ids)

    ids = sorted(i for i in gym.registry if i.startswith("predef_env/"))
    if text not in ids:
        _fail(f"must be a registered id, one of {ids}, got {text!r}")
    return text


controller_config_arg = _yaml_config_arg(
    "controller", "A controller config (path or shipped name): found and parsed (built with the env).")
train_config_arg = _yaml_config_arg(
    "train", "A train config YAML (path or shipped name): found and parsed (keys are checked with "
    "the algorithm, before training).")


DEST_TYPES: dict[str, Callable[[str], Any]] = {
    "seed": _typed(seed_int, "seed"),
    "episodes": _typed(positive_int, "positive int"),
    "n": _typed(positive_int, "positive int"),
    "timesteps": _typed(positive_int, "positive int"),
    "dpi": _typed(positive_int, "positive int"),
    "n_envs": _typed(positive_int, "positive int"),
    "n_trials": _typed(positive_int, "positive int"),
    "workers": _typed(positive_int, "positive int"),
    "verbose": _typed(nonnegative_int, "int >= 0"),
    "band": _typed(positive_float, "positive float"),
    "dt": _typed(positive_float, "positive float"),
    "t_final": _typed(positive_float, "positive float"),
}
