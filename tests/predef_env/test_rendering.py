"""Rendering: rgb_array frames, human mode (SDL dummy driver), RecordVideo, vector env frames,
determinism with and without a render mode, and the errors (unknown mode, missing extra)."""

import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import predef_env
from predef_env import ENV_ID, QuantizedElectromechEnv
from predef_env.config import ConfigError
from predef_env.quantizer import HysteresisQuantizer, IdentityQuantizer, UniformQuantizer
from predef_env.rendering import INSTALL_HINT, TraceBuffer, quantizer_levels, tile_frames

IDS = sorted(i for i in gym.registry if i.startswith("predef_env/"))


def _actions(env: gym.Env, n: int, seed: int = 0, space: gym.Space | None = None) -> np.ndarray:
    """n actions inside the (single) action space, small enough not to diverge at once."""
    space = env.action_space if space is None else space
    rng = np.random.default_rng(seed)
    scale = np.minimum(space.high, 50.0)
    return (scale * rng.uniform(-1.0, 1.0, (n,) + space.shape)).astype(space.dtype)


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_frames_change_over_an_episode(env_id):
    env = gym.make(env_id, render_mode="rgb_array", max_episode_steps=60)
    assert "rgb_array" in env.metadata["render_modes"] and env.metadata["render_fps"] > 0
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8
    assert first.ndim == 3 and first.shape[2] == 3
    frames = [first]
    for a in _actions(env, 60):
        _, _, term, trunc, _ = env.step(a)
        frames.append(env.render())
        if term or trunc:
            break
    assert all(f.shape == first.shape for f in frames)
    changed = [not np.array_equal(a, b) for a, b in zip(frames, frames[1:])]
    assert sum(changed) >= len(changed) - 1  # t is printed: every frame differs
    assert len(np.unique(frames[-1].reshape(-1, 3), axis=0)) > 5  # drawn, not blank
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_observations_with_and_without_rendering(env_id):
    runs = []
    for mode in (None, "rgb_array"):
        env = gym.make(env_id, render_mode=mode, max_episode_steps=80)
        obs, _ = env.reset(seed=3)
        out = [obs]
        for a in _actions(env, 80, seed=1):
            obs, reward, term, trunc, _ = env.step(a)
            out.append(np.append(obs, reward))
            if mode is not None:
                env.render()
            if term or trunc:
                break
        runs.append(out)
        env.close()
    assert len(runs[0]) == len(runs[1])
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_checker_passes_with_rgb_array(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # the checker also tries "human"
    env = gym.make(ENV_ID, render_mode="rgb_array", u_max=100.0).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The reproduction id's action space is in the paper's units on purpose.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")
        gym_check_env(env)  # includes the render check


def test_human_mode_headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make(ENV_ID, render_mode="human", max_episode_steps=5)
    assert env.unwrapped.metadata["render_fps"] == 100  # 1 / dt
    env.reset(seed=0)  # human mode draws after reset and every step
    for a in _actions(env, 5):
        env.step(a)
    assert env.render() is None
    window = env.unwrapped._window
    assert window is not None and window.screen.get_size() == (640, 400)
    env.close()
    assert env.unwrapped._window is None


def test_render_without_mode_warns_and_returns_none():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match='render_mode="rgb_array"'):
        assert env.unwrapped.render() is None


def test_unknown_render_mode_names_the_key():
    with pytest.raises(ConfigError, match="render_mode"):
        QuantizedElectromechEnv(render_mode="ansi")
    with pytest.raises(ConfigError, match="render_mode"):
        predef_env.QuantizedElectromechVectorEnv(2, render_mode="rgb_arrays")


def test_missing_pygame_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)  # import pygame raises ImportError
    env = QuantizedElectromechEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0], dtype=np.float32))  # stepping needs no pygame
    with pytest.raises(gym.error.DependencyNotInstalled, match=r'pip install "predef-env\[render\]"'):
        env.render()
    assert INSTALL_HINT == 'pip install "predef-env[render]"'


def test_record_video_writes_a_playable_file(tmp_path):
    import imageio.v3 as iio
    from gymnasium.wrappers import RecordVideo

    env = gym.make(ENV_ID, render_mode="rgb_array", max_episode_steps=40)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda i: True, disable_logger=True)
    env.reset(seed=0)
    for a in _actions(env, 40):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    env.close()
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
    frames = iio.imread(videos[0])  # all frames, decoded by imageio-ffmpeg (moviepy's dependency)
    assert frames.ndim == 4 and frames.shape[1:] == (400, 640, 3)
    assert frames.shape[0] == 41  # the reset frame and one per step
    assert frames.std() > 1.0


@pytest.mark.parametrize("backend", ["loop", "arrays"])
def test_vector_env_renders_sub_envs(backend):
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        render_mode="rgb_array", backend=backend)
    assert envs.render_mode == "rgb_array"
    envs.reset(seed=0)
    acts = _actions(envs, 10, space=envs.single_action_space)
    for a in acts:
        envs.step(np.repeat(a[None], 3, axis=0))
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 1  # render_envs=1: sub-env 0
    single = gym.make(ENV_ID, render_mode="rgb_array")
    single.reset(seed=0)
    for a in acts:
        single.step(a)
    # sub-env 0 is the single env (the arrays backend agrees to rounding: a stray pixel at most)
    differ = np.any(frames[0] != single.render(), axis=2)
    assert differ.mean() <= (0.0 if backend == "loop" else 1e-3)
    envs.close()


def test_vector_env_grid_and_sb3_tiling():
    from stable_baselines3.common.vec_env.base_vec_env import tile_images

    from predef_env import SB3VecEnvAdapter

    envs = predef_env.QuantizedElectromechVectorEnv(4, render_mode="rgb_array", render_envs=4,
                                                   u_max=100.0)
    venv = SB3VecEnvAdapter(envs)
    venv.reset()
    for _ in range(5):
        venv.step(np.full((4, 1), 10.0, dtype=np.float32))
    images = venv.get_images()
    assert len(images) == 4 and all(im.shape == (400, 640, 3) for im in images)
    grid = venv.render()  # SB3 tiles get_images()
    assert grid.shape == (800, 1280, 3)
    np.testing.assert_array_equal(grid, tile_images(images))
    np.testing.assert_array_equal(tile_frames(images), grid)
    np.testing.assert_array_equal(tile_frames(images[:3]), tile_images(images[:3]))
    venv.close()


def test_vector_env_human_grid_and_errors(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    envs = predef_env.QuantizedElectromechVectorEnv(5, render_mode="human", render_envs=4)
    envs.reset(seed=0)
    envs.step(np.zeros((5, 1), dtype=np.float32))
    assert envs.render() is None
    assert envs._frames.window.screen.get_size() == (1280, 800)  # 2 x 2 grid of 640 x 400
    envs.close()
    assert envs._frames.window is None
    with pytest.raises(ConfigError, match="render_envs"):
        predef_env.QuantizedElectromechVectorEnv(2, render_mode="rgb_array", render_envs=3)
    plain = predef_env.QuantizedElectromechVectorEnv(2)
    plain.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert plain.render() is None


def test_trace_buffer_keeps_the_last_entries_in_order():
    buf = TraceBuffer(4)
    for k in range(7):
        buf.append(0.1 * k, k, k, k, k)
    np.testing.assert_allclose(buf.view()[:, 1], [3, 4, 5, 6])
    buf.append(0.0, 9, 9, 9, 9)  # an earlier time: a new episode
    assert len(buf) == 1 and buf.view()[0, 1] == 9


def test_quantizer_levels_match_the_quantizers():
    q = HysteresisQuantizer(rho=0.96, u_min=0.99)
    levels = quantizer_levels(q, 5.0)
    expect = q.levels(len(levels) + 1)
    np.testing.assert_allclose(levels, expect[:len(levels)])
    assert levels[-1] <= 5.0 < expect[len(levels)]
    np.testing.assert_allclose(quantizer_levels(UniformQuantizer(0.5), 2.0), [0.5, 1.0, 1.5, 2.0])
    assert quantizer_levels(IdentityQuantizer(), 10.0).size == 0
