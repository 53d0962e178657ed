"""Experiment grids: the YAML that ``predef sweep`` runs (:mod:`agents.learning.sweep`).

A grid (:func:`load_grid`; unknown keys are errors, and every point's train config is loaded
and its hyperparameters checked) is a list of ``blocks``, each the product
algorithm x task x residual base x budget x seed::

    study: verdict                  # Optuna study name (default: the file's stem)
    out: runs/sweeps/verdict        # run directories OUT/<group>/<agent>_s<seed>, results.csv
    heartbeat: 60                   # s between a running point's liveness records
    order: grid                     # run order: grid (blocks as written) or seed (every
                                    # point's seed 0 first, then seed 1, ...: a grid cut short
                                    # by a session has all configurations at a few seeds)
    set: {eval.freq: 20000}         # dotted train-config overrides for every point
    blocks:
      - group: RL-v0                # default: the task's short name
        algo: [ppo]
        task: [predef_env/QuantizedElectromechRL-v0]   # a registered id or a run config YAML
        base: [none, tuned, paper]  # none = from scratch; paper/tuned/a controller YAML = residual
        timesteps: 2000000          # an int, a list, or {algo: int}
        seed: [0, 1, 2, 3, 4]
        config: null                # train YAML (default configs/train/ALGO.yaml), or {algo: path}
        set: {}                     # dotted overrides; algo_set: {algo: {...}}; base_set: {base: {...}}
        env: {}                     # env settings (training and evaluation)

Agents are named ``algo``, ``algo_res`` (residual on the paper controller) or ``algo_res_<base>``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from agents.learning.config import ALGOS, load_train_config
from agents.learning.tune import TASK_RUN_CONFIGS, check_hyperparams
from agents.paths import CONFIG_DIR, PROJECT_ROOT, rel_path
from predef_env.config import ConfigError, load_yaml, reject_unknown

__all__ = ["BASES", "ORDERS", "Grid", "GridPoint", "load_grid"]

# residual base name -> controller YAML ("none": from scratch)
BASES: dict[str, Path | None] = {"none": None, "paper": CONFIG_DIR / "controller" / "paper.yaml",
                                 "tuned": CONFIG_DIR / "controller" / "tuned.yaml"}
_GRID_KEYS = ("study", "out", "heartbeat", "order", "set", "env", "description", "blocks")
ORDERS = ("grid", "seed")
_BLOCK_KEYS = ("group", "algo", "task", "base", "timesteps", "seed", "config", "set", "algo_set",
               "base_set", "env")


@dataclasses.dataclass(frozen=True)
class GridPoint:
    """One run of a grid: where it goes and the :func:`~agents.learning.training.train` call."""

    key: str  # run directory relative to the grid's out: "<group>/<agent>_s<seed>"
    group: str
    algo: str
    base: str
    task: str
    run_config: str
    timesteps: int
    seed: int
    config: str | None
    controller: str | None
    overrides: dict[str, Any]
    env: dict[str, Any]

    @property
    def residual(self) -> bool:
        return self.base != "none"

    @property
    def agent(self) -> str:
        if not self.residual:
            return self.algo
        return f"{self.algo}_res" + ("" if self.base == "paper" else f"_{Path(self.base).stem}")

    def train_command(self, out: Path) -> list[str]:
        """The equivalent ``predef train`` command line."""
        cmd = ["predef", "train", "--algo", self.algo, "--timesteps", str(self.timesteps),
               "--seed", str(self.seed), "--out", str(out), "--run-config", self.run_config]
        if self.residual:
            cmd[4:4] = ["--residual"]
            cmd += ["--controller", str(self.controller)] if self.controller else []
        if self.config:
            cmd += ["--config", self.config]
        cmd += [a for k, v in self.env.items() for a in ("--env", f"{k}={json.dumps(v)}")]
        cmd += [a for k, v in self.overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]
        return cmd + ["--no-progress-bar"]


@dataclasses.dataclass(frozen=True)
class Grid:
    path: Path
    study: str
    out: Path
    heartbeat: int
    points: tuple[GridPoint, ...]

    @property
    def digest(self) -> str:
        text = json.dumps([dataclasses.asdict(p) for p in self.points], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _as_list(value: Any, what: str) -> list[Any]:
    out = value if isinstance(value, list) else [value]
    if not out or any(v is None for v in out):
        raise ConfigError(f"{what} must be a value or a non-empty list, got {value!r}")
    return out




def _resolve(p: str, base_dir: Path) -> Path:
    for root in (base_dir, PROJECT_ROOT, Path.cwd()):
        if (root / p).exists():
            return (root / p).resolve()
    raise ConfigError(f"file {p!r} not found (relative to {base_dir}, {PROJECT_ROOT} or the cwd)")


def load_grid(path: str | Path, out: str | Path | None = None) -> Grid:
    """Read and check a grid YAML (see module docstring); every point's config is loaded and
    its hyperparameters checked against the algorithm's class. ``out`` replaces the grid's."""
    path = Path(path)
    data = load_yaml(path)
    reject_unknown(f"grid {path}", data, _GRID_KEYS)
    base_dir = path.resolve().parent
    blocks = data.get("blocks")
    if not isinstance(blocks, list) or not blocks:
        raise ConfigError(f"grid {path}: blocks must be a non-empty list of mappings")
    heartbeat = int(data.get("heartbeat", 60))
    if heartbeat <= 0:
        raise ConfigError(f"grid {path}: heartbeat must be > 0 s, got {heartbeat}")
    order = data.get("order", "grid")
    if order not in ORDERS:
        raise ConfigError(f"grid {path}: order must be one of {list(ORDERS)}, got {order!r}")
    points: dict[str, GridPoint] = {}
    for i, block in enumerate(blocks):
        where = f"grid {path}: blocks[{i}]"
        if not isinstance(block, Mapping):
            raise ConfigError(f"{where} must be a mapping")
        reject_unknown(where, block, _BLOCK_KEYS)
        for need in ("algo", "task", "timesteps", "seed"):
            if need not in block:
                raise ConfigError(f"{where}: {need} is required")
        for p in _block_points(block, data, base_dir, where):
            if p.key in points:
                raise ConfigError(f"{where}: point {p.key!r} appears twice (give blocks a group)")
            points[p.key] = p
    ordered = list(points.values())
    if order == "seed":  # stable: within a seed, the points keep the grid's order
        ordered.sort(key=lambda p: p.seed)
    out_dir = Path(out) if out is not None else Path(data.get("out") or f"runs/sweeps/{path.stem}")
    if not out_dir.is_absolute():
        out_dir = PROJECT_ROOT / out_dir if out is None else out_dir.resolve()
    return Grid(path, str(data.get("study") or path.stem), out_dir, heartbeat, tuple(ordered))


def _block_points(block: Mapping[str, Any], grid: Mapping[str, Any], base_dir: Path, where: str):
    algos = _as_list(block["algo"], f"{where}: algo")
    for a in algos:
        if a not in ALGOS:
            raise ConfigError(f"{where}: algo must be one of {list(ALGOS)}, got {a!r}")
    bases = _as_list(block.get("base", "none"), f"{where}: base")
    ts = block["timesteps"]
    for task, base, algo in itertools.product(_as_list(block["task"], f"{where}: task"), bases, algos):
        if task in TASK_RUN_CONFIGS:
            run_config, short = TASK_RUN_CONFIGS[task], task.split("/")[-1]
        elif isinstance(task, str) and task.endswith((".yaml", ".yml")):
            run_config, short = _resolve(task, base_dir), Path(task).stem
        else:
            raise ConfigError(f"{where}: task must be one of {sorted(TASK_RUN_CONFIGS)} or a run "
                              f"config YAML, got {task!r}")
        if base in BASES:
            controller = BASES[base]
        elif isinstance(base, str) and base.endswith((".yaml", ".yml")):
            controller = _resolve(base, base_dir)
        else:
            raise ConfigError(f"{where}: base must be one of {list(BASES)} or a controller YAML, "
                              f"got {base!r}")
        config = block.get("config")
        if isinstance(config, Mapping):
            config = config.get(algo)
        config_path = str(_resolve(config, base_dir)) if config else None
        overrides = {**(grid.get("set") or {}), **(block.get("set") or {}),
                     **((block.get("algo_set") or {}).get(algo) or {}),
                     **((block.get("base_set") or {}).get(base) or {})}
        cfg = load_train_config(algo, config_path, overrides)
        check_hyperparams(algo, cfg)  # overrides applied by load_train_config
        budgets = ts.get(algo) if isinstance(ts, Mapping) else ts
        for steps, seed in itertools.product(_as_list(budgets, f"{where}: timesteps ({algo})"),
                                             _as_list(block["seed"], f"{where}: seed")):
            if not isinstance(steps, int) or steps <= 0:
                raise ConfigError(f"{where}: timesteps must be positive integers, got {steps!r}")
            if not isinstance(seed, int):
                raise ConfigError(f"{where}: seed must be integers, got {seed!r}")
            group = str(block.get("group") or short)
            p = GridPoint("", group, algo, base, str(task), rel_path(run_config), steps, int(seed),
                          rel_path(Path(config_path)) if config_path else None,
                          rel_path(controller) if controller else None, overrides,
                          {**(grid.get("env") or {}), **(block.get("env") or {})})
            yield dataclasses.replace(p, key=f"{group}/{p.agent}_s{seed}")
