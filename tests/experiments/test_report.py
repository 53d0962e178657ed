"""predef report on small synthetic inputs (no training, no simulation), and the committed
analytic rows against a fresh evaluation."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from agents.experiments import policy_runs
from agents.experiments import report as rep
from agents.paths import PROJECT_ROOT
from predef_env.config import ConfigError
from predef_env.tasks import reference_returns

V0, ROBUST = rep.RL_TASKS
TARGETS_FILE = PROJECT_ROOT / "studies" / "rl_leaderboard" / "targets.py"
targets = rep.load_targets(TARGETS_FILE)
N_EP, N_MC = 6, 10


def _anchor(task: str, score: float) -> float:
    """The return whose normalised score is ``score``."""
    ref = reference_returns()["tasks"][task]
    lo, hi = ref["zero"]["mean_return"], ref["oracle"]["mean_return"]
    return lo + score / 100.0 * (hi - lo)


def _store(run_dir, task, scores, iae, settled, max_err):
    ev = run_dir / "evaluation"
    ev.mkdir(parents=True)
    with (ev / "episodes.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, ["episode", "return", "iae", "max_abs_error_after_T", "settled_by_T",
                                "duration"])
        w.writeheader()
        for i, (s, a) in enumerate(zip(scores, iae)):
            w.writerow({"episode": i, "return": _anchor(task, s), "iae": a,
                        "max_abs_error_after_T": 0.01, "settled_by_T": True, "duration": 40.0})
    mc = run_dir / "montecarlo"
    mc.mkdir()
    ts = [1.0 if s else float("inf") for s in settled]
    (mc / "summary.json").write_text(json.dumps({"settling_times": ts, "predefined_time": 20.0,
                                                 "max_abs_error_after_T": max_err, "diverged": 0,
                                                 "n": len(ts)}))


@pytest.fixture
def synthetic(tmp_path):
    rng = np.random.default_rng(0)
    for task in rep.RL_TASKS:
        for k, name in enumerate(rep.ANALYTIC):  # scores 10, 30, ..., 90 (oracle best)
            _store(tmp_path / "analytic" / task.split("/")[-1] / name, task,
                   np.full(N_EP, 10.0 + 20 * k), np.full(N_EP, 1.0 - 0.1 * k), [True] * N_MC,
                   [0.02] * N_MC)
    for seed in range(3):  # a learned agent above every analytic row on RL-v0
        run = tmp_path / "learned" / f"ppo_s{seed}"
        _store(run, V0, 95 + rng.uniform(0, 2, N_EP), rng.uniform(0.1, 0.2, N_EP), [True] * N_MC,
               [0.005] * N_MC)
        (run / "model.zip").write_bytes(b"not a model")
        (run / "resolved_config.yaml").write_text(yaml.safe_dump(
            {"algo": "ppo", "residual_agent": False, "seed": seed, "timesteps": 1000,
             "run_config_resolved": {"env_id": V0}}))
        (run / "train_summary.json").write_text(json.dumps({"timesteps": 800, "stopped_by": "plateau"}))
        np.savez(run / "evaluations.npz", timesteps=np.array([400, 800]),
                 results=np.array([[_anchor(V0, 50.0)] * 2, [_anchor(V0, 90.0 + seed)] * 2]))
    with (tmp_path / "learned" / "results.csv").open("w", newline="") as fh:  # a sweep's table
        w = csv.DictWriter(fh, ["point", "task", "agent", "seed", "budget", "timesteps", "run_dir"])
        w.writeheader()
        for seed in range(3):
            w.writerow({"point": f"RL-v0/ppo_s{seed}", "task": V0, "agent": "ppo", "seed": seed,
                        "budget": 1000, "timesteps": 800,
                        "run_dir": str(tmp_path / "learned" / f"ppo_s{seed}")})
    return tmp_path


def test_plain_run_folders_are_one_row_each(synthetic):
    (synthetic / "learned" / "results.csv").unlink()
    runs = rep.find_runs([synthetic / "learned"])
    assert sorted(r.agent for r in runs) == [f"ppo@1k:ppo_s{s}" for s in range(3)]
    assert {r.stopped_by for r in runs} == {"plateau"}


def test_report_tables_targets_figures_and_best(synthetic):
    docs = synthetic / "docs"
    docs.mkdir()
    (docs / "RL_RESULTS.md").write_text(f"# head\n\n{rep.MARK_BEGIN}\nold\n{rep.MARK_END}\n\ntail\n")
    bare = rep.report([synthetic / "learned"], docs, synthetic / "analytic", compute=False, reps=50)
    assert "### Targets" not in bare and "| **met** |" not in bare  # no targets without a file
    text = rep.report([synthetic / "learned"], docs, synthetic / "analytic", synthetic / "best",
                      compute=False, reps=50, targets=TARGETS_FILE)
    board = (docs / "LEADERBOARD.md").read_text()
    for name in rep.ANALYTIC:
        assert f"| {name} |" in board
    oracle_line = next(line for line in board.splitlines() if line.startswith("| oracle |"))
    assert "| 90.0 [90.0, 90.0] |" in oracle_line  # constant scores: a point interval
    ppo_line = next(line for line in board.splitlines() if line.startswith("| ppo |"))
    assert "| 3 | 800 (1000; plateau) |" in ppo_line and "1.00 [1.00, 1.00]" in ppo_line  # P(> tuned)
    assert "| **met** |" in text and "not yet measured" in text  # target 1 met; 2, 3 unmeasured
    doc = (docs / "RL_RESULTS.md").read_text()
    assert doc.startswith("# head") and doc.rstrip().endswith("tail") and "old" not in doc
    assert (docs / "figures" / "rl" / "profile_QuantizedElectromechRL-v0.png").exists()
    assert (docs / "figures" / "rl" / "learning_curves_QuantizedElectromechRL-v0.png").exists()
    best = synthetic / "best" / "QuantizedElectromechRL-v0"
    assert (best / "model.zip").exists() and (best / "evaluation" / "episodes.csv").exists()
    # a second report replaces its section (idempotent) and the best folder
    rep.report([synthetic / "learned"], docs, synthetic / "analytic", synthetic / "best",
               compute=False, reps=50, targets=TARGETS_FILE)
    assert (docs / "RL_RESULTS.md").read_text() == doc


def test_a_bad_targets_file_is_named(tmp_path):
    missing = tmp_path / "none.py"
    with pytest.raises(ConfigError, match="none.py.*no such file"):
        rep.load_targets(missing)
    broken = tmp_path / "broken.py"
    broken.write_text("import not_a_module_here\n")
    with pytest.raises(ConfigError, match="broken.py.*does not import.*ModuleNotFoundError"):
        rep.load_targets(broken)
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    with pytest.raises(ConfigError, match="empty.py.*defines no function targets"):
        rep.load_targets(empty)


def test_missing_evaluation_with_no_compute_is_named(synthetic):
    (synthetic / "learned" / "ppo_s0" / "montecarlo" / "summary.json").unlink()
    with pytest.raises(ConfigError, match="montecarlo"):
        rep.report([synthetic / "learned"], synthetic / "docs", synthetic / "analytic", compute=False,
                   reps=20)
    with pytest.raises(ConfigError, match="no such folder"):
        rep.find_runs([synthetic / "nope"])


COMMITTED = rep.PROJECT_ROOT / "results" / "rl" / "analytic"


@pytest.mark.skipif(not COMMITTED.exists(), reason="analytic rows not committed yet")
@pytest.mark.parametrize("name", rep.ANALYTIC)
@pytest.mark.parametrize("task", rep.RL_TASKS)
def test_committed_analytic_rows_reproduce(task, name, tmp_path):
    """The first 2 of the 20 stored episodes of each analytic row, evaluated afresh through
    the task adapter (episode seeds are prefix-stable), give the stored numbers."""
    from agents.experiments.evaluate import evaluate

    run = next(r for r in rep.analytic_runs(COMMITTED, [task]) if r.agent == name)
    stored = rep.load_evaluation(run, compute=False)["episodes"]
    evaluate(run.policy_spec, run.run_config, episodes=2, seed=rep.SEED, out=tmp_path / "ev")
    fresh = policy_runs.read_episodes(tmp_path / "ev" / "episodes.csv")
    for key in ("return", "iae", "duration"):
        np.testing.assert_allclose(fresh[key], stored[key][:2], rtol=1e-9, err_msg=key)


def test_two_sweep_tables_keep_their_rows_apart(tmp_path):
    """The same grid point of two studies (e.g. a pilot and its rerun) is two rows, each
    agent tagged with its folder; one table alone keeps the plain agent names."""
    folders = []
    for study in ("pilot", "rerun"):
        folder = tmp_path / study
        (folder / "ppo_s0").mkdir(parents=True)
        (folder / "results.csv").write_text(
            "point,task,agent,seed,budget,timesteps,run_dir\n"
            f"RL-v0/ppo_s0,{rep.RL_TASKS[0]},ppo,0,1000,1000,{folder / 'ppo_s0'}\n")
        folders.append(folder)
    assert [r.agent for r in policy_runs.find_runs(folders)] == ["ppo (pilot)", "ppo (rerun)"]
    assert [r.agent for r in policy_runs.find_runs(folders[:1])] == ["ppo"]


def _row(agent, iaes, settled, max_err, task=V0, learned=True):
    """A report Row of one run per entry of ``iaes`` (episode IAEs) without files."""
    runs = [SimpleNamespace(seed=s, learned=learned) for s in range(len(iaes))]
    evals = [{"episodes": {"iae": np.asarray(a, float), "duration": np.full(len(a), 40.0)},
              "mc_settled": np.asarray(f, float), "mc_max_error": np.asarray(m, float)}
             for a, f, m in zip(iaes, settled, max_err)]
    return rep.Row(task, agent, runs, evals)


def _point_stats(rows, iae, settled):
    return {(r.task, r.agent): {"iae": SimpleNamespace(point=iae[r.agent]),
                                "settled": SimpleNamespace(point=settled[r.agent])} for r in rows}


def test_targets_judge_each_policy_as_one_run():
    """Targets 1 and 2 name the best single run over all rows: one seed of a residual on tuned that
    halves the tuned IAE with every MC start settled meets target 2 though its row's IQM does not;
    target 1 takes a run of a row whose IQM settled fraction is not the highest."""
    tuned = _row("tuned", [[100.0] * 4], [[1, 0]], [[0.5, np.inf]], learned=False)
    res = _row("ppo_res_tuned", [[10.0] * 4, [90.0] * 4, [90.0] * 4], [[1, 1], [1, 0], [0, 0]],
               [[0.04, 0.03], [0.02, np.inf], [np.inf, np.inf]])
    other = _row("ppo", [[1.0] * 4] * 2, [[1, 1], [1, 1]], [[0.02, 0.02], [0.005, 0.008]])
    rows = [tuned, res, other]
    st = _point_stats(rows, {"tuned": 100.0, "ppo_res_tuned": 90.0, "ppo": 1.0},
                      {"tuned": 0.5, "ppo_res_tuned": 0.5, "ppo": 1.0})
    (t1, v1, m1), (t2, v2, m2) = targets(rows, st)[:2]
    assert v1 == "met" and "ppo seed 1" in m1 and "0.008 rad" in m1
    assert v2 == "met" and "ppo_res_tuned seed 0" in m2 and "90.0 % below" in m2
    assert "1 of the row's 3 runs" in m2 and "row IQM: IAE 10.0 % below" in m2
    res.evals[0]["mc_settled"][1] = 0  # no run at 100 % settled any more
    v2 = targets(rows, st)[1][1]
    assert v2 == "not met"


def test_robust_target_takes_the_best_run_against_the_best_analytic_row():
    from agents.experiments.stats import Estimate

    def scored(agent, scores, learned=True):
        r = _row(agent, [[1.0] * len(s) for s in scores], [[1]] * len(scores), [[0.0]] * len(scores),
                 task=ROBUST, learned=learned)
        for e, s in zip(r.evals, scores):
            e["episodes"]["normalized_score"] = np.asarray(s, float)
        return r

    oracle = scored("oracle", [[101.0, 102.0, 101.5, 101.5]], learned=False)
    ppo = scored("ppo", [[90.0] * 4, [103.0, 104.0, 103.0, 104.0]])  # seed 1: IQM 103.5
    rows = [oracle, ppo]
    st = {(ROBUST, "oracle"): {"score": Estimate(101.5, 101.0, 102.0)},
          (ROBUST, "ppo"): {"score": Estimate(96.0, 90.0, 103.5)}}
    verdict, text = targets(rows, st)[2][1:]
    assert verdict == "met" and "ppo seed 1: IQM 103.50 [103.00, 104.00]" in text
    assert "(oracle) 101.50 [101.00, 102.00]" in text and "no clear difference" not in text
    assert "P(run's score > oracle's) 1.00" in text  # every episode above every oracle episode
    ppo.evals[1]["episodes"]["normalized_score"][:] = [101.8, 102.2, 101.9, 102.1]
    verdict, text = targets(rows, st)[2][1:]
    # above, inside the interval, but every episode above the oracle's median ones: P excludes 0.5
    assert verdict == "met" and "the IQM intervals overlap, but P(run's score > oracle's)" in text
    ppo.evals[1]["episodes"]["normalized_score"][:] = [101.0, 102.0, 101.6, 101.6]
    verdict, text = targets(rows, st)[2][1:]
    assert verdict == "met" and "no clear difference" in text  # above by 0.1, a tie
    ppo.evals[1]["episodes"]["normalized_score"][:] = 101.0
    assert targets(rows, st)[2][1] == "not met"


def test_best_run_is_one_that_never_ends_early_before_the_highest_score():
    """``--best`` ranks by evaluation episodes ended early, then by the Monte Carlo starts run to
    the end, then by the score: a run that scores highest but ends Monte Carlo starts at a
    limit (inf max error) loses to one that runs every start to the end."""
    def ev(scores, ended=0, mc_inf=0):
        dur = np.full(len(scores), 40.0)
        dur[:ended] = 3.0
        return {"episodes": {"normalized_score": np.asarray(scores, float), "duration": dur},
                "mc_max_error": np.array([np.inf] * mc_inf + [0.004] * (10 - mc_inf))}

    precise_but_fails = ev([100.2] * 4, mc_inf=1)
    never_fails = ev([99.8] * 4)
    ends_an_episode = ev([101.0] * 4, ended=1)
    ranked = sorted([precise_but_fails, never_fails, ends_an_episode], key=rep._best_key,
                    reverse=True)
    assert ranked == [never_fails, precise_but_fails, ends_an_episode]
    assert rep._best_key(never_fails) == (0, 1.0, pytest.approx(99.8))


def test_report_best_folder_skips_a_run_that_fails_monte_carlo_starts(synthetic):
    """The synthetic ppo_s0 gets the top score but two of its 10 Monte Carlo starts end early:
    the best folder holds another seed's run, and its line says so."""
    run = synthetic / "learned" / "ppo_s0"
    mc = json.loads((run / "montecarlo" / "summary.json").read_text())
    mc["max_abs_error_after_T"] = [float("inf")] * 2 + [0.005] * (N_MC - 2)
    (run / "montecarlo" / "summary.json").write_text(json.dumps(mc))
    with (run / "evaluation" / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r["return"] = _anchor(V0, 100.0)
    with (run / "evaluation" / "episodes.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    docs = synthetic / "docs"
    docs.mkdir()
    text = rep.report([synthetic / "learned"], docs, synthetic / "analytic", synthetic / "best",
                      compute=False, reps=20)
    line = next(x for x in text.splitlines() if x.startswith("* QuantizedElectromechRL-v0:"))
    assert "ppo_s0" not in line and "100.0 % of the Monte Carlo starts run to the end" in line
