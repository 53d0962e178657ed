"""The gathered tables of a results folder (written by agents.experiments.gather_runs, read by
agents.experiments.stored_runs) hold what its per-model files held: the report made from
them alone is the report made from the files."""

from __future__ import annotations

import csv
import json
import math
import shutil

import numpy as np
import pytest
import yaml

from agents.experiments import gather_runs, policy_runs, stored_runs
from agents.experiments import report as rep
from agents.outputs import write_json
from predef_env.config import ConfigError
from predef_env.tasks import reference_returns

V0 = rep.RL_TASKS[0]
N_EP, N_MC = 5, 8
COLUMNS = ["episode", "seed", "return", "iae", "max_abs_error_after_T", "settled_by_T", "duration"]


def _ret(score: float, task: str = V0) -> float:
    ref = reference_returns()["tasks"][task]
    lo, hi = ref["zero"]["mean_return"], ref["oracle"]["mean_return"]
    return lo + score / 100.0 * (hi - lo)


def _evaluation(folder, rng, score, task=V0):
    """An evaluation/ and a montecarlo/ as predef evaluate and predef montecarlo write them."""
    from agents.experiments.evaluate import LOW_IS_WORSE
    from agents.experiments.metrics import summarize

    rows = [{"episode": i, "seed": 100 + i, "return": _ret(score + rng.uniform(0, 3), task),
             "iae": rng.uniform(0.1, 0.3), "max_abs_error_after_T": rng.uniform(0.001, 0.02),
             "settled_by_T": bool(i % 4), "duration": 40.0 if i else 12.5} for i in range(N_EP)]
    (folder / "evaluation").mkdir(parents=True)
    with (folder / "evaluation" / "episodes.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS)
        w.writeheader()
        w.writerows({k: repr(v) if isinstance(v, float) else v for k, v in r.items()} for r in rows)
    summary = {"policy": folder.name, "n_episodes": N_EP, "seed": 0, "band": 0.05,
               "metrics": COLUMNS[2:]}
    summary.update({k: summarize([float(r[k]) for r in rows], "low" if k in LOW_IS_WORSE else "high")
                    for k in COLUMNS[2:]})
    write_json(summary, folder / "evaluation" / "summary.json")
    ts = [0.5, float("inf"), *rng.uniform(0, 2, N_MC - 2)]
    err = [0.004, None, float("inf"), *rng.uniform(0, 0.01, N_MC - 3)]
    write_json({"settling_times": ts, "max_abs_error_after_T": err, "predefined_time": 1.0,
                "diverged": 1, "n": N_MC, "seed": 0, "band": 0.05}, folder / "montecarlo" / "summary.json")


@pytest.fixture
def results(tmp_path, monkeypatch):
    """A sweep folder (results.csv, runs with best models) and a folder of train runs."""
    monkeypatch.setattr(policy_runs, "PROJECT_ROOT", tmp_path)
    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(1)
    for task in rep.RL_TASKS:
        for k, name in enumerate(rep.ANALYTIC):
            _evaluation(tmp_path / "analytic" / task.split("/")[-1] / name, rng, 20.0 + 15 * k, task)
    sweep = tmp_path / "sweep"
    for seed in range(3):
        run = sweep / "RL-v0" / f"ppo_s{seed}"
        _evaluation(run, rng, 90.0)
        _evaluation(run / "best", rng, 92.0)
        for name in ("model.zip", "best_model.zip", "best/model.zip"):
            (run / name).write_bytes(b"a model")
        (run / "resolved_config.yaml").write_text(yaml.safe_dump(
            {"algo": "ppo", "seed": seed, "timesteps": 1000, "run_config_resolved": {"env_id": V0},
             "out": str(tmp_path / "elsewhere" / "x")}))
        (run / "train_summary.json").write_text(json.dumps({"timesteps": 900, "stopped_by": None}))
        np.savez(run / "evaluations.npz", timesteps=np.array([300, 600, 900]),
                 results=rng.uniform(-5, 190, (3, 2)).astype(np.float32),
                 ep_lengths=np.full((3, 2), 4000, dtype=np.int32))
    with (sweep / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["point", "task", "agent", "seed", "budget", "timesteps", "run_dir"])
        w.writerows([f"RL-v0/ppo_s{s}", V0, "ppo", s, 1000, 900, f"sweep/RL-v0/ppo_s{s}"] for s in range(3))
    train = tmp_path / "train" / "RL-v0" / "sac_s0"
    _evaluation(train, rng, 70.0)
    (train / "model.zip").write_bytes(b"a model")
    (train / "train_summary.json").write_text(json.dumps({"timesteps": 2000, "stopped_by": "budget"}))
    (train / "resolved_config.yaml").write_text(yaml.safe_dump(
        {"algo": "sac", "seed": 0, "timesteps": 2000, "run_config_resolved": {"env_id": V0}}))
    return tmp_path


def _report(root, name):
    docs = root / name  # the folders as a user names them: relative to the current directory
    rep.report(["sweep", "train"], docs, root / "analytic", root / f"{name}_best", compute=False, reps=30)
    figs = {f.name: f.read_bytes() for f in sorted((docs / "figures" / "rl").iterdir())}
    return (docs / "LEADERBOARD.md").read_text(), (docs / "RL_RESULTS.md").read_text(), figs


def test_report_from_the_tables_alone_is_the_report_from_the_files(results):
    before = _report(results, "before")
    held = gather_runs.gather(results / "sweep") + gather_runs.gather(results / "train")
    assert {f.name for f in held} >= {"episodes.csv", "summary.json", "evaluations.npz",
                                      "train_summary.json", "resolved_config.yaml"}
    for f in held:
        f.unlink()
    for run in (results / "sweep" / "RL-v0").iterdir():
        shutil.rmtree(run / "best")  # the EvalCallback best's copy: its run keeps best_model.zip
    after = _report(results, "after")
    assert "| 2000 (2000; budget) |" in after[0]  # the train run's summary, from the tables
    assert after[0] == before[0].replace("/before", "/after")
    assert after[1] == before[1].replace("/before", "/after")
    assert after[2] == before[2] and len(after[2]) == 3  # two profiles, one set of curves
    best = results / "after_best" / "QuantizedElectromechRL-v0"
    assert json.loads((best / "source.json").read_text())["which"] in ("best", "final")
    assert (best / "model.zip").read_bytes() == b"a model"
    with (best / "evaluation" / "episodes.csv").open() as fh:
        assert list(csv.DictReader(fh))[0]["episode"] == "0"


def test_tables_give_back_the_values_of_the_files(results):
    run = results / "sweep" / "RL-v0" / "ppo_s1"
    npz = dict(np.load(run / "evaluations.npz"))
    mc = json.loads((run / "montecarlo" / "summary.json").read_text())
    with (run / "evaluation" / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    gather_runs.gather(results / "sweep", old_roots=[str(results / "elsewhere")])
    store = stored_runs.open_stored(results / "sweep")
    assert store.episode_rows(run) == rows and store.episode_rows("RL-v0/ppo_s1") == rows
    m = store.montecarlo("RL-v0/ppo_s1")
    assert m["predefined_time"] == 1.0 and m["diverged"] == 1 and m["n"] == N_MC
    assert m["settling_times"][1] == math.inf and math.isnan(m["max_abs_error_after_T"][1])
    assert np.array_equal(m["max_abs_error_after_T"][3:], mc["max_abs_error_after_T"][3:])
    curve = store.curve("RL-v0/ppo_s1")
    for k, v in npz.items():
        assert curve[k].dtype == v.dtype and np.array_equal(curve[k], v)
    assert store.has_file("RL-v0/ppo_s1", "best_model.zip") and "RL-v0/ppo_s1/best" in store
    assert store.resolved_config("RL-v0/ppo_s1")["out"] == "x"  # another checkout's path: relative
    summary = json.loads((run / "evaluation" / "summary.json").read_text())
    assert store.evaluation_summary("RL-v0/ppo_s1")["iae"] == summary["iae"]
    with (results / "sweep" / "runs.csv").open() as fh:
        table = {r["dir"]: r for r in csv.DictReader(fh)}
    assert table["RL-v0/ppo_s1/best"]["which"] == "best" and table["RL-v0/ppo_s1"]["seed"] == "1"
    assert float(table["RL-v0/ppo_s1"]["mc_worst_max_error"]) == math.inf


def test_a_summary_that_is_not_its_episodes_is_refused(results):
    f = results / "sweep" / "RL-v0" / "ppo_s0" / "evaluation" / "summary.json"
    data = json.loads(f.read_text())
    data["iae"]["mean"] += 1e-9
    f.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="iae"):
        gather_runs.gather(results / "sweep")
    assert not stored_runs.is_gathered(results / "sweep")  # nothing written
