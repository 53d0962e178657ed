"""Each committed best learned policy (results/rl/best/<task>/, written by ``predef report
--best``) is a model directory that ``predef evaluate`` takes as it is, and its stored
evaluation reproduces."""

from __future__ import annotations

import numpy as np
import pytest

from agents.experiments import policy_runs
from agents.experiments import report as rep
from agents.paths import PROJECT_ROOT

BEST = PROJECT_ROOT / "results" / "rl" / "best"
TASK_DIRS = sorted(p for p in BEST.iterdir() if p.is_dir()) if BEST.exists() else []


def test_every_rl_task_has_a_best_model():
    """One folder per RL task, no other, each a model directory (weights, normalisation,
    the run's config) with its stored evaluation."""
    assert [p.name for p in TASK_DIRS] == sorted(t.split("/")[-1] for t in rep.RL_TASKS)
    for best in TASK_DIRS:
        for name in ("model.zip", "vecnormalize.pkl", "resolved_config.yaml",
                     "evaluation/episodes.csv"):
            assert (best / name).is_file(), best / name


@pytest.mark.parametrize("best", TASK_DIRS, ids=[p.name for p in TASK_DIRS])
def test_stored_evaluation_of_the_best_model_reproduces(best, tmp_path):
    from agents.experiments.evaluate import evaluate

    stored = policy_runs.read_episodes(best / "evaluation" / "episodes.csv")
    n = len(stored["return"])
    evaluate(str(best), None, episodes=n, seed=rep.SEED, out=tmp_path / "ev")  # its own config
    fresh = policy_runs.read_episodes(tmp_path / "ev" / "episodes.csv")
    for key in ("return", "iae", "max_abs_error_after_T", "duration"):
        np.testing.assert_allclose(fresh[key], stored[key], rtol=1e-9, atol=1e-12, err_msg=key)
