"""Training and evaluation speed of ``predef train`` / ``predef evaluate`` against SB3 on Pendulum-v1.

Called by ``python benchmarks/bench.py --training-only [--repeats R]`` (and by the full run).
Each repeat measures, in this process and one after the other:

* the baselines: SB3 PPO, SAC and TD3 with their defaults (``MlpPolicy``, device cpu, one
  torch thread) learning on ``gymnasium.make("Pendulum-v1")``: env-steps / s of ``learn``
  alone (after construction; PPO 4096 steps = 2 rollouts, SAC/TD3 ``OFF_STEPS`` steps with
  the default ``learning_starts`` 100);
* ``predef train --algo A --timesteps T --out TMP --no-progress-bar`` (the shipped
  configs/train/A.yaml: vector env, EvalCallback, checkpoints, saving), timed as a whole
  subprocess (interpreter start, imports, model construction, evaluations included):
  T / wall-clock, and its ``learn()`` alone (``train_summary.json``). PPO at two budgets
  (``PPO_BUDGETS``): 61 440 steps (15 updates, the scale the shipped config was tuned at)
  and 491 520 (120 updates of 4096, a quarter of the verdict grid's 2M-step runs); the PPO
  target is judged at the second, as a run of that size is what training is used for, and
  at 61 440 steps a fixed start-up that no training code can remove (interpreter, the torch
  and SB3 imports, torch._dynamo imported by torch's optimiser on first use: seconds; the
  "outside learn()" column) is a large share of the command;
* one in-training evaluation of the PPO run's eval env (3 rows x 4000 steps) by SB3's
  ``evaluate_policy`` and by ``BatchedEvalCallback`` (:func:`evaluation_times`);
* ``predef evaluate --policy TMP/ppo --episodes 20 --out TMP/eval`` (no --config: the model
  directory's own evaluation settings, 4000-step episodes, batched), wall clock;
* in the first ``SBX_REPEATS`` repeats only (to keep a 3-repeat run within about 6 minutes):
  the baselines with sbx-rl's classes (when installed; a short warm-up ``learn`` first, so
  that JAX's compilation is not timed) and ``predef train --backend sbx`` at the short
  budgets.

The ratios divide a ``predef train`` rate by the SB3 default rate of the same algorithm in
the same repeat. Reported: median and min-max over the repeats that measured them.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym

from agents.outputs import dumps_json, read_json

ROOT = Path(__file__).resolve().parents[1]
TRAIN_STEPS = {"ppo": 61440, "sac": 3000, "td3": 3000}  # predef train --timesteps (short)
PPO_BUDGETS = (61440, 491520)  # 15 and 120 PPO updates of 64 x 64 steps; the target: the last
OFF_STEPS = 600  # SAC/TD3 baseline learn() steps
EVAL_EPISODES = 20
SBX_REPEATS = 1  # repeats that also measure sbx (its runs take about a minute per repeat)


def baseline_rate(lib: str, algo: str) -> float:
    """env-steps/s of ``lib``'s ALGO (SB3 defaults) learning on Pendulum-v1 (learn() only)."""
    import importlib

    module = importlib.import_module(lib)
    cls = getattr(module, algo.upper())
    kw = {"device": "cpu"} if lib == "stable_baselines3" else {}
    model = cls("MlpPolicy", gym.make("Pendulum-v1"), seed=0, verbose=0, **kw)
    steps = 4096 if algo == "ppo" else OFF_STEPS
    if lib == "sbx":  # JIT compilation warm-up (past learning_starts), not timed
        model.learn(2048 if algo == "ppo" else 200)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def _predef(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from agents.cli import main; "
                    "sys.exit(main(sys.argv[1:]))", *args], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": "1"})
    return time.perf_counter() - t0


def train_rate(algo: str, out: Path, backend: str = "sb3", steps: int | None = None
               ) -> tuple[float, float, float]:
    """``predef train`` env-steps/s: the whole command (steps made / wall clock), its
    ``learn()`` alone (``train_summary.json``: evaluations and checkpoints included, start-up,
    imports and model construction not), and the seconds of the command outside ``learn()``."""
    wall = _predef(["train", "--algo", algo, "--timesteps", str(steps or TRAIN_STEPS[algo]),
                    "--out", str(out), "--no-progress-bar", "--backend", backend])
    summary = read_json(out / "train_summary.json")
    return summary["timesteps"] / wall, summary["steps_per_s"], wall - summary["wall_clock_s"]


def evaluation_times() -> tuple[float, float]:
    """Wall clock (s) of one in-training evaluation of ``predef train --algo ppo`` (its eval
    env: 3 rows x 4000 steps, VecNormalize): SB3's ``evaluate_policy`` (a torch ``predict``
    per step) and :class:`agents.learning.callbacks.BatchedEvalCallback`'s (numpy actor)."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learning.callbacks import BatchedEvalCallback
    from agents.learning.config import load_train_config
    from agents.learning.model import make_model
    from agents.learning.vec_envs import VecFixedSeeds, build_vec_env

    cfg = load_train_config("ppo", overrides={"n_envs": 4, "hyperparams.batch_size": 256})
    model = make_model(cfg, False, VecNormalize(build_vec_env(cfg, False, 4)), 0, None, 0)
    n = cfg.eval.episodes
    ev = VecNormalize(VecFixedSeeds(build_vec_env(cfg, False, n, evaluation=True),
                                    [100_000 + i for i in range(n)]), training=False, norm_reward=False)
    callback = BatchedEvalCallback(ev, n_eval_episodes=n, warn=False)
    callback.init_callback(model)
    t0 = time.perf_counter()
    evaluate_policy(model, ev, n_eval_episodes=n, deterministic=True)
    t1 = time.perf_counter()
    callback.evaluate(callback._actor())
    return t1 - t0, time.perf_counter() - t1


def one_repeat(tmp: Path, sbx: bool) -> dict[str, float]:
    import torch

    torch.set_num_threads(1)
    r: dict[str, float] = {}
    for algo in ("ppo", "sac", "td3"):
        r[f"sb3 {algo}"] = baseline_rate("stable_baselines3", algo)
        if sbx:
            r[f"sbx {algo}"] = baseline_rate("sbx", algo)
        for steps in (PPO_BUDGETS if algo == "ppo" else (TRAIN_STEPS[algo],)):
            key = _key(algo, steps)
            r[f"predef {key}"], r[f"learn {key}"], r[f"outside {key}"] = train_rate(
                algo, tmp / _run_dir(algo, steps), steps=steps)
        if sbx:
            r[f"predef sbx {algo}"], r[f"learn sbx {algo}"], _ = train_rate(
                algo, tmp / f"{algo}_sbx", "sbx")
    r["eval sb3 s"], r["eval batched s"] = evaluation_times()
    r["evaluate s"] = _predef(["evaluate", "--policy", str(tmp / _run_dir("ppo", PPO_BUDGETS[0])),
                               "--episodes", str(EVAL_EPISODES), "--out", str(tmp / "eval")])
    return r


def _key(algo: str, steps: int) -> str:
    return f"{algo} {steps}"


def _run_dir(algo: str, steps: int) -> str:
    return f"{algo}_{steps}"


def _stat(values: list[float], fmt: str) -> str:
    if len(values) == 1:
        return f"{format(values[0], fmt)} (1 run)"
    return (f"{format(statistics.median(values), fmt)} ({format(min(values), fmt)}-"
            f"{format(max(values), fmt)})")


def training_lines(repeats: int, load, machine: str) -> list[str]:
    """Markdown lines: rates and ratios, median (min-max) over ``repeats`` repeats."""
    try:
        import sbx  # noqa: F401
        has_sbx = True
    except ImportError:
        has_sbx = False
    runs = []
    start_load = load()
    t0 = time.perf_counter()
    for i in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(one_repeat(Path(tmp), has_sbx and i < SBX_REPEATS))
        print(f"training repeat {i + 1}/{repeats}: {dumps_json(runs[-1], indent=None)}; load {load()}; "
              f"{time.perf_counter() - t0:.0f} s so far", flush=True)
    total_s = time.perf_counter() - t0

    def col(key: str) -> list[float]:
        return [r[key] for r in runs if key in r]

    def ratio(key: str, algo: str) -> list[float]:
        return [r[key] / r[f"sb3 {algo}"] for r in runs if key in r]

    n_sbx = len(col("sbx ppo"))
    sbx_note = (f"; sbx columns: {n_sbx} repeat{'s' if n_sbx > 1 else ''} (`SBX_REPEATS`)"
                if has_sbx else "")
    lines = [f"Machine: {machine} (before the training repeats: {start_load}; the {repeats} "
             f"repeats took {total_s / 60:.1f} min).", "",
             f"Training (`predef train`, whole command) and SB3/sbx on Pendulum-v1 (defaults, "
             f"learn() only), env-steps/s, median (min-max) over {repeats} repeats{sbx_note}. "
             f"\"outside learn()\": seconds of the command before and after `learn()` "
             f"(interpreter, imports, env and model construction, saving):", "",
             "| algo | `--timesteps` | SB3 Pendulum-v1 | sbx Pendulum-v1 | sbx / SB3 | predef train "
             "| ratio vs SB3 | its learn() alone, ratio | outside learn() (s) "
             "| predef train --backend sbx | ratio vs SB3 | target |",
             "|---|" + "---:|" * 10 + "---|"]
    targets = {"ppo": 10.0, "sac": 3.0, "td3": 3.0}
    verdicts = {}
    for algo in ("ppo", "sac", "td3"):
        budgets = PPO_BUDGETS if algo == "ppo" else (TRAIN_STEPS[algo],)
        for steps in budgets:
            key = _key(algo, steps)
            whole = ratio(f"predef {key}", algo)
            cells = [algo, f"{steps:,}", _stat(col(f"sb3 {algo}"), ",.0f")]
            if has_sbx:
                cells += [_stat(col(f"sbx {algo}"), ",.0f"),
                          _stat(ratio(f"sbx {algo}", algo), ".2f")]
            else:
                cells += ["(sbx not installed)", ""]
            cells += [_stat(col(f"predef {key}"), ",.0f"), _stat(whole, ".2f"),
                      _stat(ratio(f"learn {key}", algo), ".2f"),
                      _stat(col(f"outside {key}"), ".1f")]
            if has_sbx and steps == TRAIN_STEPS[algo]:
                cells += [_stat(col(f"predef sbx {algo}"), ",.0f"),
                          _stat(ratio(f"predef sbx {algo}", algo), ".2f")]
            else:
                cells += ["", ""]
            target = targets[algo]
            if steps == budgets[-1]:
                med = statistics.median(whole)
                verdicts[algo] = (med, med >= target)
                cells.append(f">= {target:g}x: {'met' if med >= target else 'NOT met'} (median)")
            else:
                cells.append(f"(judged at {budgets[-1]:,} steps)")
            lines.append("| " + " | ".join(cells) + " |")
    short, long = (statistics.median(ratio(f"predef {_key('ppo', b)}", "ppo")) for b in PPO_BUDGETS)
    lines += ["", f"PPO target (>= 10x SB3 PPO's default env-steps/s, whole command) judged at "
              f"{PPO_BUDGETS[-1]:,} steps: {long:.2f}x ({'met' if verdicts['ppo'][1] else 'NOT met'}). "
              f"At {PPO_BUDGETS[0]:,} steps the same command reaches {short:.2f}x: its "
              f"{statistics.median(col('outside ' + _key('ppo', PPO_BUDGETS[0]))):.1f} s outside "
              f"learn() are fixed, and are a larger share of a shorter run."]
    lines += ["", f"One in-training evaluation of `predef train --algo ppo` (3 rows x 4000 steps): "
              f"SB3's `evaluate_policy` {_stat(col('eval sb3 s'), '.2f')} s, `BatchedEvalCallback` "
              f"(numpy actor) {_stat(col('eval batched s'), '.2f')} s."]
    ev = col("evaluate s")
    lines += ["", f"`predef evaluate --policy RUN/ppo --episodes {EVAL_EPISODES}` (4000-step episodes, "
              f"one vector env, whole command): {_stat(ev, '.1f')} s (target <= 10 s: "
              f"{'met' if statistics.median(ev) <= 10 else 'NOT met'}, median)."]
    return lines


START, END = "<!-- training-speed:start -->", "<!-- training-speed:end -->"
SECTION_HEAD = """## Training and evaluation speed

Written by the command below (`benchmarks/training_speed.py` says what is timed); the full
`bench.py --write` run keeps this section as it is.

```
{command}
```

What makes `predef train` fast: it steps the batched vector env
(`QuantizedElectromechVectorEnv` through `SB3VecEnvAdapter`, agents/learning/vec_envs.py)
with the residual controller batched (one `predict` on all rows per step) instead of a
DummyVecEnv of single envs, and the shipped configs trade gradient work per sample for
speed: PPO 64 envs x 64 steps = 4096 samples per update, minibatches of 1024 for 5 epochs
(20 gradient steps per 4096 samples, against SB3's default 320 per 2048); SAC and TD3 4 envs
with 2 gradient steps per vector step (update-to-data ratio 0.5 instead of 1) and [64, 64]
networks (SB3's default is [256, 256]). Whether these settings learn as well as the old ones
is for the learned-vs-analytic campaign to show; the speed is measured here. The
EvalCallback (`BatchedEvalCallback`, agents/learning/callbacks.py) runs its episodes as rows
of one vector env (3 rows x 4000 steps per evaluation) with a numpy float64 copy of the
actor, made once per evaluation (SB3's `evaluate_policy` spent most of an evaluation in its
per-step torch `predict`; both timed below), and steps the wrapper stack as its layers'
array maps (`agents.learning.vec_envs.step_maps`: no per-row info dicts); the single env
under the vector env's loop backend computes its step on plain floats. PPO evaluates every
20 000 steps, so a 491 520-step run makes 24 evaluations (288 000 env steps, 3 rows at a
time), against 7 680 training steps of 64 rows.

Two PPO budgets, both the whole command: 61 440 steps, the scale the shipped config was
tuned at, and 491 520 (120 updates, a quarter of the verdict grid's 2M-step runs), at which
the target is judged: "whole command" includes the interpreter start, the torch/SB3 imports
and torch._dynamo, which torch's optimiser imports on first use (`Optimizer.add_param_group`
and `step` are wrapped by `torch._disable_dynamo`; no clean way around it for training),
seconds that do not grow with the budget (the "outside learn()" column) and so weigh most
on the short run. `predef evaluate` does not build the SB3 model (nor its optimiser, so no
torch._dynamo): the deterministic actor is rebuilt from `model.zip`'s weights
(`agents.learning.loader.saved_actor`).

The machine (2 cores) was shared with other helpers' test runs, tuning and benchmarks
during the run (load averages below; above 2, processes wait for a core): rates are lower
than on a quiet machine, and the ratios, which divide by a baseline measured in the same
repeat, move by tens of percent between repeats.

"""


def kept_section(doc: Path) -> str:
    """The training section of ``doc`` (with its markers), or "" if it has none."""
    text = doc.read_text() if doc.is_file() else ""
    if START in text and END in text:
        return "\n" + text[text.index(START):text.index(END) + len(END)] + "\n"
    return ""


def write_section(doc: Path, body: str, command: str) -> None:
    """Put ``body`` into ``doc``'s training section (replacing it, or appended)."""
    text = doc.read_text() if doc.is_file() else ""
    section = f"{START}\n{SECTION_HEAD.replace('{command}', command)}{body}{END}"
    if START in text and END in text:
        text = text[:text.index(START)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    doc.write_text(text)
