"""What writing a checkpoint through :mod:`agents.atomic` costs against SB3's plain save.

A SAC model on Pendulum-v1 with a 200,000-transition replay buffer (its pickle holds the
whole preallocated buffer) is saved five times each way, model zip + replay buffer, into a
temporary folder; the medians are printed (docs/reliability.md quotes them)::

    python benchmarks/atomic_writes.py
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path


def _median_s(write: Callable[[int], object], repeats: int = 5) -> float:
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        write(i)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    import gymnasium as gym
    from stable_baselines3 import SAC

    from agents.atomic import save_model, save_replay_buffer

    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=200_000, learning_starts=10**9)
    model.learn(2000)  # a few transitions, no gradient step
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        plain = _median_s(lambda i: (model.save(folder / f"plain{i}.zip"),
                                     model.save_replay_buffer(folder / f"plain{i}.pkl")))
        atomic = _median_s(lambda i: (save_model(model, folder / f"atomic{i}.zip"),
                                      save_replay_buffer(model, folder / f"atomic{i}.pkl")))
        mib = (folder / "atomic0.pkl").stat().st_size / 2**20
    print(f"replay buffer {mib:.1f} MiB + model zip: SB3's save {plain * 1e3:.0f} ms, "
          f"agents.atomic (temporary name, fsync, rename) {atomic * 1e3:.0f} ms (medians of 5)")


if __name__ == "__main__":
    main()
