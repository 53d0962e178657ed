"""A policy trained on an RL id (raw observations + VecNormalize) acts in the id's scaled
observations through agents.policy.load_policy exactly as on the raw ones it was trained on."""

from __future__ import annotations

import numpy as np

from agents.learning.loader import load_policy_dir
from agents.policy import load_policy
from agents.run_config import RunConfig, make_env

TASK = "predef_env/QuantizedElectromechRL-v0"


def test_learned_policy_reads_raw_observations_on_an_rl_id(tmp_path, tiny):
    from agents.learning.training import train

    out = tmp_path / "ppo"
    train("ppo", timesteps=256, seed=0, out=out, progress_bar=False,
          run_config="configs/tasks/QuantizedElectromechRL-v0.yaml",
          overrides={**tiny.algo["ppo"], "eval.freq": 10_000, "eval.n_episodes": 1,
                     "env_overrides": {"t_final": 1.0}, "checkpoint_freq": 10_000})
    run = RunConfig(env_id=TASK)
    scaled, raw = make_env(run), make_env(run, normalize_obs=False)
    assert scaled.unwrapped.config.normalize_obs and not raw.unwrapped.config.normalize_obs
    policy = load_policy(str(out), run, scaled)  # as predef evaluate / montecarlo load it
    trained = load_policy_dir(out, raw)  # the policy on what the trainers fed it
    obs_s, _ = scaled.reset(seed=3)
    obs_r, _ = raw.reset(seed=3)
    for _ in range(50):
        a_s, _ = policy.predict(obs_s)
        a_r, _ = trained.predict(obs_r)
        np.testing.assert_allclose(a_s, a_r, rtol=1e-6, atol=1e-7)
        obs_s, *_ = scaled.step(a_s)
        obs_r, *_ = raw.step(a_r)
