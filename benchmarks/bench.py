"""Speed of the environments, the controller and SB3 training, as ratios against Pendulum-v1.

Usage::

    python benchmarks/bench.py [--quick]

Prints one Markdown table (and the machine it ran on). Every figure is the best of several
timed windows (the machine has 2 cores shared with other processes; the best window is the
least disturbed one), and every ratio divides by a Pendulum-v1 figure measured in the same
process:

* env-steps/s of ``gymnasium.make("Pendulum-v1")`` and of our single env (``gymnasium.make``,
  default settings), one step per call, resetting at episode end;
* env-steps/s of our vector env (``gymnasium.make_vec(..., vectorization_mode=
  "vector_entry_point")``) at N in {1, 64, 1024, 4096}: N * steps / time; and, for the same N,
  Gymnasium's Pendulum vector env (``vector_entry_point`` if Pendulum-v1 has one, else the
  ``sync`` SyncVectorEnv) and Gymnasium's native numpy CartPole vector env for reference;
* the two batched kernels of the vector step on their own at N = 4096
  (``HeldInputIntegrator.advance``, ``Quantizer.batch``) and their share of the step;
* the controller's ``control_law(t, x, eta_hat)`` per call (one state, and one batched call
  over 4096 states), if ``agents.control.backstepping`` is importable;
* SB3 PPO (MlpPolicy, 1024 env-steps per rollout, device cpu, one torch thread) training
  env-steps/s on our env and on Pendulum-v1 (one env; and 8 envs: our vector env through
  ``SB3VecEnvAdapter`` against a DummyVecEnv of Pendulum-v1), and the share of training time
  spent inside the environment's step/reset;
* the randomised task (``--randomised-only`` prints just this ratio; target >= 20x
  Pendulum-v1): our vector env at N = 1024 with parameter randomisation (+-20 %), measurement
  noise, a random reference and the load disturbance with a random phase, in 200-step
  episodes (``max_episode_steps=200``), so that every sub-environment resets every 200 steps;
* the RL ids (``--rl-only`` prints just these): env-steps/s of each with random actions in
  [-1, 1] (resets included), single env and vector env at N = 1024;
* the MPC controller (``--mpc-only`` prints just this table; ``kind: mpc``,
  configs/controller/mpc.yaml): the time of each ``predict`` of the controller (through its
  task adapter) on QuantizedElectromechRL-v0's reference episodes (seed 0, the first two, all
  4000 steps each; ``--quick``: the first 1000 steps of one), wall and CPU, median and 99th
  percentile, the median of the steps that called the QP solver, each as a ratio to the
  control period dt and to one Pendulum-v1 step (``gymnasium.make``, measured here); and the
  median batched ``predict`` over the first 300 steps (``--quick``: 100) of 1024 episodes in
  the vector env, per row, as ``predef montecarlo`` calls it;
* rendering (``--render-only`` prints just this table): ``rgb_array`` frames/s of
  ``env.render()`` on our default id after 600 steps (a full 5 s chart window), and of
  step + render (one frame per step, as ``RecordVideo`` records), against Pendulum-v1's
  ``render()`` in the same process (target: >= 100 frames/s).

Actions are drawn once before timing; our env's actions are u in rad/s^3, uniform in
[-50, 50] (about the paper's steady-state level; 4000-step episodes, so the vector timings
contain no resets).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import predef_env  # noqa: E402  (registers the id)

ENV_ID = predef_env.ENV_ID
ROOT = Path(__file__).resolve().parents[1]


def best_rate(run: Callable[[int], None], per_call: int, repeats: int, window_s: float) -> float:
    """Best (largest) rate of ``repeats`` timed windows of about ``window_s`` seconds each.

    ``run(k)`` makes k calls of ``per_call`` units (env-steps, states) each; returns units/s.
    A warm-up call sizes the windows.
    """
    k = 1
    while True:  # warm-up, and find k calls that take >= 1/10 of a window
        t0 = time.perf_counter()
        run(k)
        dt = time.perf_counter() - t0
        if dt >= window_s / 10 or k >= 1 << 20:
            break
        k *= 4
    n = max(1, int(k * window_s / dt))
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(n)
        best = max(best, n * per_call / (time.perf_counter() - t0))
    return best


def single_env_rate(env: gym.Env, repeats: int, window_s: float, seed: int = 0) -> float:
    """Env-steps/s of a single env, resetting when an episode ends."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    lo, hi = np.maximum(low, -50.0), np.minimum(high, 50.0)
    acts = rng.uniform(lo, hi, (1024,) + env.action_space.shape).astype(env.action_space.dtype)

    def run(k: int) -> None:
        step, reset = env.step, env.reset
        for i in range(k):
            _, _, term, trunc, _ = step(acts[i & 1023])
            if term or trunc:
                reset()

    return best_rate(run, 1, repeats, window_s)


def vector_env_rate(envs: gym.vector.VectorEnv, repeats: int, window_s: float,
                    seed: int = 0) -> float:
    """Env-steps/s (N * steps / s) of a vector env (autoreset inside the env)."""
    envs.reset(seed=seed)
    space = envs.single_action_space
    rng = np.random.default_rng(seed)
    if isinstance(space, gym.spaces.Box):
        lo, hi = np.maximum(space.low, -50.0), np.minimum(space.high, 50.0)
        acts = [rng.uniform(lo, hi, (envs.num_envs,) + space.shape).astype(space.dtype)
                for _ in range(8)]
    else:
        envs.action_space.seed(seed)
        acts = [envs.action_space.sample() for _ in range(8)]

    def run(k: int) -> None:
        step = envs.step
        for i in range(k):
            step(acts[i & 7])

    return best_rate(run, envs.num_envs, repeats, window_s)


def pendulum_vector(n: int) -> tuple[gym.vector.VectorEnv, str]:
    try:
        return gym.make_vec("Pendulum-v1", num_envs=n, vectorization_mode="vector_entry_point"), \
            "vector_entry_point"
    except gym.error.Error:
        return gym.make_vec("Pendulum-v1", num_envs=n, vectorization_mode="sync"), "sync"


class StepTimer(gym.Wrapper):
    """Accumulates the wall time spent in the wrapped env's step and reset (s)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - t0
        return out

    def reset(self, **kwargs):
        t0 = time.perf_counter()
        out = self.env.reset(**kwargs)
        self.seconds += time.perf_counter() - t0
        return out


def ppo_rate(make_env: Callable[[], gym.Env], steps: int) -> tuple[float, float]:
    """SB3 PPO (n_steps 1024, cpu) training env-steps/s and the share of time in the env."""
    from stable_baselines3 import PPO

    env = StepTimer(make_env())
    model = PPO("MlpPolicy", env, n_steps=1024, batch_size=64, device="cpu", seed=0, verbose=0)
    env.seconds = 0.0
    t0 = time.perf_counter()
    model.learn(steps)
    total = time.perf_counter() - t0
    return steps / total, env.seconds / total


def ppo_vec_rate(make_venv: Callable[[], object], steps: int) -> tuple[float, float]:
    """As :func:`ppo_rate` for an SB3 VecEnv of n envs (n_steps 1024 // n per env)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class VecTimer(VecEnvWrapper):
        seconds = 0.0

        def reset(self):
            t0 = time.perf_counter()
            out = self.venv.reset()
            self.seconds += time.perf_counter() - t0
            return out

        def step_wait(self):
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - t0
            return out

        def step_async(self, actions):
            t0 = time.perf_counter()
            self.venv.step_async(actions)
            self.seconds += time.perf_counter() - t0

    venv = VecTimer(make_venv())
    model = PPO("MlpPolicy", venv, n_steps=1024 // venv.num_envs, batch_size=64, device="cpu",
                seed=0, verbose=0)
    venv.seconds = 0.0
    t0 = time.perf_counter()
    model.learn(steps)
    total = time.perf_counter() - t0
    return steps / total, venv.seconds / total


def render_lines(repeats: int, window_s: float) -> list[str]:
    """Markdown lines: rgb_array frames/s of render() (and step + render), ours vs Pendulum-v1."""
    def frames(env_id: str, with_step: bool) -> float:
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=0)
        acts = np.random.default_rng(0).uniform(-1.0, 1.0, (1024,) + env.action_space.shape)
        acts = (acts * np.minimum(env.action_space.high, 50.0)).astype(env.action_space.dtype)
        for i in range(600):  # fill the charts' trailing window
            env.step(acts[i & 1023])
        env.render()

        def run(k: int) -> None:
            for i in range(k):
                if with_step:
                    _, _, term, trunc, _ = env.step(acts[i & 1023])
                    if term or trunc:
                        env.reset()
                env.render()

        rate = best_rate(run, 1, repeats, window_s)
        env.close()
        return rate

    pend = frames("Pendulum-v1", False)
    rows = [("Pendulum-v1, render()", pend), (f"ours ({ENV_ID}), render()", frames(ENV_ID, False)),
            ("Pendulum-v1, step + render()", frames("Pendulum-v1", True)),
            (f"ours ({ENV_ID}), step + render()", frames(ENV_ID, True))]
    ours = rows[1][1]
    out = ["", "Rendering, render_mode='rgb_array' (ours: 640 x 400 frames, pygame; Pendulum-v1: "
           "500 x 500); ratio against Pendulum-v1 render():", "",
           "| rendering | frames/s | time per frame | ratio vs Pendulum-v1 render() |",
           "|---|---:|---:|---:|"]
    out += [f"| {what} | {rate:,.0f} | {_fmt_time(1.0 / rate)} | {rate / pend:.2f} |"
            for what, rate in rows]
    out += ["", f"Target: >= 100 rgb_array frames/s: {ours:,.0f} "
            f"({'met' if ours >= 100 else 'NOT met'})."]
    return out


def controller_rates(repeats: int, window_s: float) -> list[tuple[str, int, float]]:
    """control_law calls/s: one state, and one batched call over 4096 states (states/s)."""
    try:
        from agents.control.backstepping import PredefinedTimeBackstepping
    except ImportError:
        return []
    ctrl = PredefinedTimeBackstepping.from_config(ROOT / "configs" / "controller" / "paper.yaml")
    x, eta = np.array([0.1, 0.1, 0.1]), ctrl.eta_hat0

    def one(k: int) -> None:
        law = ctrl.control_law
        for i in range(k):
            law(0.01 * i, x, eta)

    rows = [("controller control_law, one state", 1,
             best_rate(one, 1, repeats, window_s))]
    nb = 4096
    rng = np.random.default_rng(0)
    xb, eb = rng.uniform(-1, 1, (nb, 3)), np.tile(eta, (nb, 1))
    tb = np.full(nb, 0.5)

    def batch(k: int) -> None:
        for _ in range(k):
            ctrl.control_law(tb, xb, eb)

    rows.append(("controller control_law, batched", nb,
                 best_rate(batch, nb, repeats, window_s)))
    return rows


# The randomised task (the vector env's array paths for every random draw).
RANDOMISED_TASK = dict(param_randomization=0.2, measurement_noise=[1e-3, 1e-2, 0.0],
                       reference="random", max_episode_steps=200,
                       load_disturbance={"bias": 0.5, "amplitude": 1.0, "omega": 2.0,
                                         "random_phase": True})
RANDOMISED_ROW = ("ours, vector env, randomised task (parameters +-20 %, noise, random reference, "
                  "disturbance with random phase; 200-step episodes)")


def randomised_task_rate(repeats: int, window_s: float, n: int = 1024) -> float:
    """Env-steps/s of the vector env on :data:`RANDOMISED_TASK`, resets included.

    Every sub-environment truncates at step 200 and is reset on the next step (NEXT_STEP
    autoreset), so any 200 consecutive ``step`` calls hold exactly one reset of every
    sub-environment: each timed window is a whole number of such blocks (about
    ``window_s``), and the best of ``repeats`` windows is taken as elsewhere.
    """
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        **RANDOMISED_TASK)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-50.0, 50.0, (n, 1)).astype(np.float32) for _ in range(8)]
    steps = RANDOMISED_TASK["max_episode_steps"]

    def block() -> float:
        t0 = time.perf_counter()
        for i in range(steps):
            envs.step(acts[i & 7])
        return time.perf_counter() - t0

    blocks = max(1, round(window_s / block()))  # the first block is the warm-up
    best = max(n * steps * blocks / sum(block() for _ in range(blocks)) for _ in range(repeats))
    envs.close()
    return best


def rl_rows(repeats: int, window_s: float) -> list[tuple[str, int, float, str]]:
    """Env-steps/s of the RL ids: single env (gymnasium.make) and vector env at N = 1024.

    Actions uniform in [-1, 1] (a random voltage policy): episodes end at the current limit
    after a few hundred steps, so these rates include the resets (autoreset in the vector env).
    """
    from predef_env.tasks import TASKS

    out = []
    for env_id in TASKS:
        name = env_id.split("/")[1]
        out.append((f"ours, {name}, gymnasium.make (random actions, with resets)", 1,
                    single_env_rate(gym.make(env_id), repeats, window_s), "env-steps/s"))
        envs = gym.make_vec(env_id, num_envs=1024, vectorization_mode="vector_entry_point")
        out.append((f"ours, {name}, vector env (make_vec vector_entry_point; backend "
                    f"{envs.backend})", 1024, vector_env_rate(envs, repeats, window_s),
                    "env-steps/s"))
        envs.close()
    return out


def kernel_rates(n: int, repeats: int, window_s: float) -> list[tuple[str, int, float, str]]:
    """The two batched kernels of the vector step on their own, at the default settings."""
    env = predef_env.QuantizedElectromechEnv()
    rng = np.random.default_rng(0)
    x, q = rng.uniform(-1.0, 1.0, (n, env.order)), rng.uniform(-50.0, 50.0, n)
    us = [rng.uniform(-50.0, 50.0, n) for _ in range(8)]
    state = env.quantizer.init_batch(n)

    def advance(k: int) -> None:
        for _ in range(k):
            env.integrator.advance(x, q)

    def quantize(k: int) -> None:
        for i in range(k):
            env.quantizer.batch(us[i & 7], state)

    return [("  of which HeldInputIntegrator.advance (kernel)", n,
             best_rate(advance, n, repeats, window_s), "env-steps/s"),
            ("  of which Quantizer.batch (hysteresis)", n,
             best_rate(quantize, n, repeats, window_s), "env-steps/s")]


def mpc_lines(repeats: int, window_s: float, quick: bool) -> list[str]:
    """Markdown lines: the MPC's solve time per control step against dt and a Pendulum-v1 step."""
    from agents.control import build_controller
    from agents.control.task_adapter import TaskAdapter
    from agents.experiments.seeding import episode_seeds
    from predef_env.config import load_yaml

    env = gym.make("predef_env/QuantizedElectromechRL-v0")
    dt = env.unwrapped.dt
    spec = {**load_yaml(ROOT / "configs" / "controller" / "mpc.yaml"), "dt": dt}
    ctrl = build_controller(spec, env)
    pol = TaskAdapter(ctrl, env)
    wall, cpu, qp = [], [], []
    steps = 1000 if quick else env.unwrapped.n_steps
    for seed in episode_seeds(0, 20)[:1 if quick else 2]:
        obs, _ = env.reset(seed=seed)
        pol.reset()
        for _ in range(steps):
            solves = ctrl.solver_stats["qp_solves"]
            t0, c0 = time.perf_counter(), time.process_time()
            action, _ = pol.predict(obs)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            if ctrl.solver_stats["qp_solves"] > solves:
                qp.append(wall[-1])
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
    stats = ctrl.solver_stats
    n, batch_steps = 1024, 100 if quick else 300
    venv = gym.make_vec("predef_env/QuantizedElectromechRL-v0", num_envs=n,
                        vectorization_mode="vector_entry_point")
    obs_b, _ = venv.reset(seed=0)
    batched = build_controller(spec, env)
    pol_b = TaskAdapter(batched, env)
    times = []
    for _ in range(batch_steps):  # the first seconds of n episodes: their transients included
        t0 = time.perf_counter()
        action, _ = pol_b.predict(obs_b)
        times.append(time.perf_counter() - t0)
        obs_b, *_ = venv.step(action)
    per_row = float(np.median(times[1:])) / n  # the first call builds the batch's function
    venv.close()
    pend_step = 1.0 / single_env_rate(gym.make("Pendulum-v1"), repeats, window_s)
    rows = [("median, wall", np.median(wall)), ("median, CPU", np.median(cpu)),
            ("99th percentile, wall", np.percentile(wall, 99)),
            (f"median of the {len(qp)} steps that called the QP solver, wall",
             np.median(qp) if qp else float("nan")),
            (f"batched predict of {n} rows (first {batch_steps} steps of {n} episodes), median "
             "per row", per_row)]
    out = ["", f"MPC (configs/controller/mpc.yaml, solver {stats['solver']}, horizon "
           f"{ctrl.config.horizon}) on QuantizedElectromechRL-v0, {len(wall)} control steps: "
           f"{stats['unconstrained_optimum']} of {stats['control_steps']} solved in closed form "
           f"(unconstrained optimum feasible), {stats['qp_solves']} QP solves, "
           f"{stats['qp_failures']} failures; control period dt = {dt * 1e3:g} ms; one "
           f"Pendulum-v1 step {pend_step * 1e6:.1f} us (gymnasium.make, best window).", "",
           "| MPC solve time per control step | time | ratio to dt | Pendulum-v1 steps |",
           "|---|---:|---:|---:|"]
    out += [f"| {what} | {_fmt_time(t)} | {t / dt:.3f} | {t / pend_step:.1f} |" for what, t in rows]
    out += ["", f"Load average at the end: {_load()}."]
    return out


def machine() -> str:
    import stable_baselines3
    import torch

    return (f"nproc {os.cpu_count()}, {platform.processor() or platform.machine()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}, gymnasium "
            f"{gym.__version__}, stable-baselines3 {stable_baselines3.__version__}, torch "
            f"{torch.__version__}; load average at the start {_load()}; "
            f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")


def _load() -> str:
    """The 1, 5 and 15 minute load averages (runnable processes; 2 cores here)."""
    if not hasattr(os, "getloadavg"):
        return "unknown"
    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


DOC_HEAD = """# Performance

What is measured (all in one process, each figure the best of several timed windows, each
ratio against a Pendulum-v1 figure from the same run): see the docstring of
`benchmarks/bench.py`. In short: env-steps/s of `Pendulum-v1` and of our single env
(`gymnasium.make`, default settings); our vector env (`gymnasium.make_vec(...,
vectorization_mode="vector_entry_point")`, `predef_env.vector.QuantizedElectromechVectorEnv`)
at N = 1, 64, 1024, 4096 against Gymnasium's Pendulum vector env at the same N (Pendulum-v1
has no `vector_entry_point` in Gymnasium 1.4, so that is the `sync` SyncVectorEnv) and
Gymnasium's numpy CartPole vector env; the two batched kernels the vector step calls
(`HeldInputIntegrator.advance`, `Quantizer.batch`) on their own; the analytic controller's
`control_law(t, x, eta_hat)` per call; SB3 PPO training env-steps/s (MlpPolicy, cpu,
1024 env-steps per rollout) with the share of training time spent inside the environment.

The vector env has two backends with the same results: `arrays` (the batched kernels) and
`loop` (the N single envs stepped in turn); `make_vec` picks `loop` for N <= 8, where the
fixed cost of the array operations dominates. Vector env-steps/s count N env-steps per
`step()` call; "time per call" is the wall time of
one `step()` (or one `control_law`) call. Default settings: 4000-step episodes, so the
timed vector windows contain no resets, except the randomised task's (200-step episodes;
each of its windows holds whole episodes). The machine has 2 cores and other processes were
running (load average below); the best window is the least disturbed one, and the numbers
move by tens of percent between runs.

This file is written by the command below (do not edit the numbers by hand; `--quick`
gives a shorter run with fewer and shorter windows and 2048 PPO steps, printed only):

```
{command}
```

## Output of that run

"""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter windows and training runs")
    parser.add_argument("--write", metavar="PATH", help="also write the Markdown report to PATH "
                        "(docs/PERFORMANCE.md)")
    parser.add_argument("--render-only", action="store_true",
                        help="only the rendering frames/s table (printed)")
    parser.add_argument("--mpc-only", action="store_true",
                        help="only the MPC controller's solve time per control step, against "
                             "the control period and a Pendulum-v1 step (printed)")
    parser.add_argument("--rl-only", action="store_true",
                        help="only the RL ids' env-steps/s against Pendulum-v1 (printed)")
    parser.add_argument("--randomised-only", action="store_true",
                        help="only the randomised task's ratio against Pendulum-v1 (printed)")
    parser.add_argument("--training-only", action="store_true",
                        help="only predef train / predef evaluate against SB3 (and sbx) on "
                             "Pendulum-v1 (benchmarks/training_speed.py; printed)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="repeats of the training part (median and min-max; default 3)")
    args = parser.parse_args(argv)
    quick = args.quick
    warnings.filterwarnings("ignore")
    repeats, window = (3, 0.1) if quick else (15, 0.15)
    lines = [f"Machine: {machine()}", ""]
    print(lines[0], flush=True)
    if args.render_only:
        print("\n".join(render_lines(repeats, window)))
        return
    if args.mpc_only:
        print("\n".join(mpc_lines(repeats, window, quick)))
        return
    if args.training_only:
        from training_speed import training_lines

        body = "\n".join(training_lines(args.repeats, _load, machine())) + \
            f"\n\nLoad average at the end: {_load()}.\n"
        print(body)
        if args.write:
            from training_speed import write_section

            write_section(Path(args.write), body, f"python benchmarks/bench.py --training-only "
                          f"--repeats {args.repeats} --write {args.write}")
            print(f"wrote the training section of {args.write}")
        return
    if args.randomised_only:
        pend = single_env_rate(gym.make("Pendulum-v1"), repeats, window)
        rate = randomised_task_rate(repeats, window)
        print(f"| benchmark | N | env-steps/s | ratio vs Pendulum-v1 ({pend:,.0f}) |\n"
              f"|---|---:|---:|---:|\n| {RANDOMISED_ROW} | 1024 | {rate:,.0f} | "
              f"{rate / pend:.2f} |\n\nLoad average at the end: {_load()}.")
        return
    if args.rl_only:
        pend = single_env_rate(gym.make("Pendulum-v1"), repeats, window)
        print(f"| benchmark | N | env-steps/s | ratio vs Pendulum-v1 ({pend:,.0f}) |\n|---|---:|---:|---:|")
        for what, n, rate, _ in rl_rows(repeats, window):
            print(f"| {what} | {n} | {rate:,.0f} | {rate / pend:.2f} |")
        return

    import torch

    torch.set_num_threads(1)  # PPO rows: one torch thread (2 cores, shared)
    rows: list[tuple[str, int, float, str]] = []  # (what, N, rate, unit)
    pend = single_env_rate(gym.make("Pendulum-v1"), repeats, window)
    rows.append(("Pendulum-v1, gymnasium.make", 1, pend, "env-steps/s"))
    rows.append(("ours, gymnasium.make (default settings)", 1,
                 single_env_rate(gym.make(ENV_ID), repeats, window), "env-steps/s"))
    sizes = (1, 64, 1024, 4096)
    for n in sizes:
        envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
        rows.append((f"ours, vector env (make_vec vector_entry_point; backend {envs.backend})", n,
                     vector_env_rate(envs, repeats, window), "env-steps/s"))
        envs.close()
    for n, backend in ((8, "arrays"), (16, "loop")):  # either side of the automatic choice
        envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                            backend=backend)
        rows.append((f"ours, vector env (backend {backend} forced)", n,
                     vector_env_rate(envs, repeats, window), "env-steps/s"))
        envs.close()
    envs = gym.make_vec(ENV_ID, num_envs=1024, vectorization_mode="vector_entry_point",
                        reference="random", measurement_noise=[1e-3, 1e-2, 0.0],
                        load_disturbance={"bias": 0.5, "amplitude": 1.0, "omega": 2.0,
                                          "random_phase": True})
    rows.append(("ours, vector env, random reference + measurement noise + disturbance", 1024,
                 vector_env_rate(envs, repeats, window), "env-steps/s"))
    rows.append((RANDOMISED_ROW, 1024, randomised_task_rate(repeats, window), "env-steps/s"))
    rows += rl_rows(repeats, window)
    rows += kernel_rates(4096, repeats, window)
    envs.close()
    for n in sizes:
        envs, mode = pendulum_vector(n)
        rows.append((f"Pendulum-v1, make_vec {mode}", n,
                     vector_env_rate(envs, repeats, window), "env-steps/s"))
        envs.close()
    for n in (1024, 4096):
        envs = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
        rows.append(("CartPole-v1, make_vec vector_entry_point (numpy)", n,
                     vector_env_rate(envs, repeats, window), "env-steps/s"))
        envs.close()
    for what, n, rate in controller_rates(repeats, window):
        rows.append((what, n, rate, "calls/s" if n == 1 else "states/s"))

    from stable_baselines3.common.env_util import make_vec_env

    from predef_env import SB3VecEnvAdapter

    ppo_steps = 2048 if quick else 4096
    ppo_pend, share = ppo_rate(lambda: gym.make("Pendulum-v1"), ppo_steps)
    ppo_rows = [("SB3 PPO on Pendulum-v1 (gymnasium.make)", 1, ppo_pend, share)]
    ppo_rows.append(("SB3 PPO on ours (gymnasium.make)", 1,
                     *ppo_rate(lambda: gym.make(ENV_ID), ppo_steps)))
    ppo_rows.append(("SB3 PPO on Pendulum-v1 (DummyVecEnv)", 8,
                     *ppo_vec_rate(lambda: make_vec_env("Pendulum-v1", n_envs=8), ppo_steps)))
    ppo_rows.append(("SB3 PPO on ours (SB3VecEnvAdapter of the vector env)", 8,
                     *ppo_vec_rate(lambda: SB3VecEnvAdapter(gym.make_vec(
                         ENV_ID, num_envs=8, vectorization_mode="vector_entry_point")), ppo_steps)))

    lines += ["| benchmark | N | rate | unit | time per call | ratio vs Pendulum-v1 |",
              "|---|---:|---:|---|---:|---:|"]
    for what, n, rate, unit in rows:
        per = n / rate  # one call handles n units
        lines.append(f"| {what} | {n} | {rate:,.0f} | {unit} | {_fmt_time(per)} | "
                     f"{rate / pend:.2f} |")
    lines += ["", f"SB3 PPO, {ppo_steps} env-steps (MlpPolicy, n_steps 1024 in all per rollout, "
              "batch 64, 10 epochs, cpu, one torch thread); ratio against PPO on Pendulum-v1 "
              "(gymnasium.make):", "",
              "| training | n_envs | env-steps/s | share of time in the env | ratio |",
              "|---|---:|---:|---:|---:|"]
    for what, n, rate, share in ppo_rows:
        lines.append(f"| {what} | {n} | {rate:,.0f} | {100 * share:.0f}% | {rate / ppo_pend:.2f} |")
    lines += render_lines(repeats, window)
    lines += ["", "Env ratios: rate / (Pendulum-v1 gymnasium.make env-steps/s). Controller rows: "
              "control_law calls (or states) per s over the same Pendulum env-steps/s."]
    single = rows[1][2] / pend
    vec4096 = next(r for w, n, r, _ in rows if w.startswith("ours, vector env (make_vec") and n == 4096)
    ctrl = [1e6 / r for w, n, r, _ in rows if w.startswith("controller") and n == 1]
    randomised = next(r for w, _, r, _ in rows if w == RANDOMISED_ROW) / pend
    step_s = 4096 / vec4096
    kern_s = sum(4096 / r for w, n, r, _ in rows if w.startswith("  of which"))
    lines += ["", "Targets: single env >= 0.3x Pendulum-v1: "
              f"{single:.2f}x ({'met' if single >= 0.3 else 'NOT met'}); vector env at N = 4096 "
              f">= 1e6 env-steps/s: {vec4096:.3g} ({'met' if vec4096 >= 1e6 else 'NOT met'})"
              + (f"; control_law <= 50 us per call: {ctrl[0]:.1f} us "
                 f"({'met' if ctrl[0] <= 50 else 'NOT met'})" if ctrl else "") + ".",
              "", "Target: the randomised task at N = 1024 >= 20x Pendulum-v1: "
              f"{randomised:.1f}x ({'met' if randomised >= 20 else 'NOT met'}).",
              "", f"At N = 4096 the two batched kernels (advance + Quantizer.batch, timed alone) "
              f"take {1e3 * kern_s:.2f} ms of the {1e3 * step_s:.2f} ms vector step "
              f"({100 * kern_s / step_s:.0f}%).",
              "", f"Load average at the end: {_load()}."]
    print("\n".join(lines[1:]))
    if args.write:
        cmd = "python benchmarks/bench.py" + (" --quick" if quick else "") + f" --write {args.write}"
        text = DOC_HEAD.replace("{command}", cmd) + "\n".join(lines) + "\n"
        from training_speed import kept_section

        Path(args.write).write_text(text + kept_section(Path(args.write)))
        print(f"\nwrote {args.write}")


def _fmt_time(seconds: float) -> str:
    return f"{seconds * 1e6:.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


if __name__ == "__main__":
    main()
