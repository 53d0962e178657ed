"""Standard entry points on every id predef_env registers: SB3's make_vec_env (DummyVecEnv,
SubprocVecEnv with fork, forkserver and spawn) trains PPO; rl_zoo3's train, enjoy and
record_video run with the shipped hyperparameter files (configs/zoo/*.yml).

The zoo runs happen in this process (``sys.argv`` set, as the command line would): the
commands that they stand for are in configs/zoo/ppo.yml.
"""

import os
import runpy
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import predef_env  # noqa: F401  (registers the ids)
from agents.paths import PROJECT_ROOT as ROOT

IDS = sorted(i for i in gym.registry if i.startswith("predef_env/"))
ZOO_ALGOS = ("ppo", "sac")
VEC_ENVS = [
    pytest.param(DummyVecEnv, None, id="dummy"),
    pytest.param(SubprocVecEnv, "fork", id="subproc-fork"),
    pytest.param(SubprocVecEnv, "forkserver", id="subproc-forkserver", marks=pytest.mark.slow),
    pytest.param(SubprocVecEnv, "spawn", id="subproc-spawn", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("vec_env_cls, start_method", VEC_ENVS)
def test_make_vec_env_trains_ppo(env_id, vec_env_cls, start_method):
    kwargs = {} if start_method is None else {"start_method": start_method}
    # spawn and forkserver workers are fresh interpreters: gymnasium's "module:id" form imports
    # predef_env there (a script that imports predef_env at the top also works: next test).
    make_id = env_id if start_method in (None, "fork") else f"predef_env:{env_id}"
    venv = make_vec_env(make_id, n_envs=2, seed=0, vec_env_cls=vec_env_cls, vec_env_kwargs=kwargs)
    try:
        assert venv.render_mode == "rgb_array"  # what make_vec_env asks every env for
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, device="cpu",
                    seed=0)
        model.learn(256)
        assert model.num_timesteps >= 256
        frame = venv.render()  # SB3 tiles the sub-envs' frames: 2 rows of 1
        assert frame.dtype == np.uint8 and frame.shape == (800, 640, 3)
    finally:
        venv.close()


SCRIPT = """
import predef_env  # registers the ids (spawn workers re-import this main module)
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

if __name__ == "__main__":
    venv = make_vec_env({env_id!r}, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={{"start_method": "spawn"}})
    PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, device="cpu").learn(128)
    venv.close()
    print("trained")
"""


@pytest.mark.slow
def test_subproc_spawn_from_a_script_that_imports_predef_env(tmp_path):
    script = tmp_path / "train.py"
    script.write_text(SCRIPT.format(env_id=IDS[-1]))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr[-3000:]
    assert "trained" in out.stdout


def _zoo_hyperparams(algo: str) -> dict:
    with open(ROOT / "configs" / "zoo" / f"{algo}.yml") as f:
        return yaml.load(f, Loader=yaml.UnsafeLoader)  # rl_zoo3's loader


@pytest.mark.parametrize("algo", ZOO_ALGOS)
def test_zoo_files_cover_every_registered_id(algo):
    missing = sorted(set(IDS) - set(_zoo_hyperparams(algo)))
    assert not missing, f"configs/zoo/{algo}.yml has no entry for {missing}"


# Tiny budgets: one short rollout (or a few SAC updates) on one env, no evaluation.
_TINY = {"ppo": ["n_envs:1", "n_steps:64", "batch_size:64", "n_epochs:1"],
         "sac": ["learning_starts:32", "batch_size:32", "buffer_size:1000"]}


def _run_zoo(monkeypatch, module: str, args: list[str]) -> None:
    monkeypatch.setattr(sys, "argv", [module, *args])
    if module == "rl_zoo3.record_video":  # a script without a main function
        runpy.run_module(module, run_name="__main__")
    elif module == "rl_zoo3.train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


def _train(monkeypatch, tmp_path, algo: str, env_id: str) -> None:
    _run_zoo(monkeypatch, "rl_zoo3.train", [
        "--algo", algo, "--env", env_id, "--gym-packages", "predef_env",
        "--conf-file", str(ROOT / "configs" / "zoo" / f"{algo}.yml"), "-f", str(tmp_path),
        "--seed", "0", "-n", "64", "--eval-freq", "-1", "--device", "cpu", "--num-threads", "1",
        "--verbose", "0", "--hyperparams", *_TINY[algo]])


@pytest.mark.slow
@pytest.mark.parametrize("algo", ZOO_ALGOS)
@pytest.mark.parametrize("env_id", IDS)
def test_zoo_train_and_enjoy(monkeypatch, tmp_path, algo, env_id):
    _train(monkeypatch, tmp_path, algo, env_id)
    name = env_id.replace("/", "-")  # rl_zoo3's folder name for an id
    run_dir = tmp_path / algo / f"{name}_1"
    assert (run_dir / f"{name}.zip").is_file()
    _run_zoo(monkeypatch, "rl_zoo3.enjoy", [
        "--algo", algo, "--env", env_id, "--gym-packages", "predef_env", "-f", str(tmp_path),
        "--exp-id", "1", "-n", "50", "--no-render", "--device", "cpu"])


@pytest.mark.slow
def test_zoo_enjoy_renders_and_record_video_writes_a_video(monkeypatch, tmp_path):
    import imageio.v3 as iio

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env_id = "predef_env/QuantizedElectromechRL-v0" if "predef_env/QuantizedElectromechRL-v0" \
        in IDS else IDS[0]
    _train(monkeypatch, tmp_path, "ppo", env_id)
    _run_zoo(monkeypatch, "rl_zoo3.enjoy", [  # human mode, in a window (SDL's dummy driver)
        "--algo", "ppo", "--env", env_id, "--gym-packages", "predef_env", "-f", str(tmp_path),
        "--exp-id", "1", "-n", "20", "--device", "cpu"])
    # rl_zoo3's record_video has no --gym-packages: predef_env is imported here, as in
    # python -c "import predef_env, runpy; runpy.run_module('rl_zoo3.record_video', ...)"
    _run_zoo(monkeypatch, "rl_zoo3.record_video", [
        "--algo", "ppo", "--env", env_id, "-f", str(tmp_path), "--exp-id", "1", "-n", "30",
        "-o", str(tmp_path / "videos")])
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1
    frames = iio.imread(videos[0])
    assert frames.shape[1:] == (400, 640, 3) and frames.shape[0] >= 30
