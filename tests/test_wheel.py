"""A packaged install, as users make it: the wheel built from this checkout, installed in a fresh
virtual environment and run from an empty folder (no checkout on the path).

The slow tests share one venv (torch first, as CI installs it, then the wheel; pip's cache
makes the rest quick): ``predef train`` with a shipped tuned config by name; with the ``rl``
extra the README's "RL in ten lines" snippet (only ``.learn(100_000)`` -> ``.learn(256)``)
under 1 GiB of peak memory, and the learning page's rl_zoo3 train (``-n 256`` added) and enjoy
commands, both read from the docs at test time. The fast tests check the pieces that make that work.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

from agents.paths import CONFIG_DIR, PROJECT_ROOT, resolve_config, shipped_configs
from predef_env.config import ConfigError

ROOT = PROJECT_ROOT
TORCH = "torch==2.13.0"  # as .ci/run installs it before the package
BUILD_INPUTS = {"pyproject.toml", "setup.py", "README.md", "MANIFEST.in", "predef_env", "agents",
                "configs"}
PIP_TIMEOUT_S = 1800
RUN_TIMEOUT_S = 900
SNIPPET_PEAK_LIMIT = 1 << 30  # bytes: the README promises well under 1 GB


def _readme_section(heading: str) -> str:
    """The README's text from the ``## ...heading...`` line to the next ``## `` heading."""
    text = (ROOT / "README.md").read_text()
    m = re.search(rf"^## [^\n]*{re.escape(heading)}[^\n]*\n(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert m, f"README has no '## ...{heading}...' section"
    return m.group(1)


def _blocks(section: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", section, re.S)


def _run(cmd: list[str] | str, *, cwd: Path, env: dict[str, str], timeout: int = RUN_TIMEOUT_S,
         what: str) -> str:
    """Run ``cmd``; its stdout + stderr, or a failure showing their tail."""
    r = subprocess.run(cmd, cwd=cwd, env=env, shell=isinstance(cmd, str), capture_output=True,
                       text=True, timeout=timeout)
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"{what} exited {r.returncode}:\n{out[-4000:]}"
    return out


def _copy_build_inputs(dest: Path) -> None:
    """The files a wheel is built from: tracked and new (not ignored) ones when this is a git
    checkout (so no local build/, venv or link is packaged), else the folders as they are."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True)
    if listed.returncode == 0 and listed.stdout.strip():
        for name in listed.stdout.splitlines():
            src = ROOT / name
            if name.split("/", 1)[0] in BUILD_INPUTS and src.is_file() and not src.is_symlink():
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / name)
        return
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=lambda d, names: set(skip(d, names)) | {
                n for n in names if (Path(d) / n).is_symlink()})
        elif src.is_file():
            shutil.copy2(src, dest / name)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src, dist = tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist")
    _copy_build_inputs(src)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
         cwd=src, env=dict(os.environ), timeout=PIP_TIMEOUT_S, what="pip wheel")
    (path,) = dist.glob("predef_env-*.whl")
    return path


def _venv_env(bin_dir: Path) -> dict[str, str]:
    """The environment of a shell in the venv: its bin/ first, no path into this checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    # one torch thread, as predef train runs (torch_threads: 1): on a busy 2-core CI machine a
    # second thread made the snippet's PPO update 13x the CPU time
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(bin_dir.parent),
               MPLBACKEND="Agg", PIP_DISABLE_PIP_VERSION_CHECK="1", OMP_NUM_THREADS="1")
    return env


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> dict[str, str]:
    """A fresh venv with torch and the wheel (no extras); yields its shell environment."""
    home = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", str(home)], check=True, timeout=RUN_TIMEOUT_S)
    env = _venv_env(home / "bin")
    for spec in (TORCH, str(wheel)):
        _run(["python", "-m", "pip", "install", "-q", spec], cwd=home, env=env,
             timeout=PIP_TIMEOUT_S, what=f"pip install {spec}")
    return env


@pytest.fixture(scope="module")
def rl_venv(venv, wheel) -> dict[str, str]:
    """The same venv with the ``rl`` extra, installed as the README says."""
    _run(["python", "-m", "pip", "install", "-q", f"predef-env[rl] @ {wheel.as_uri()}"],
         cwd=wheel.parent, env=venv, timeout=PIP_TIMEOUT_S, what="pip install predef-env[rl]")
    return venv


# ------------------------------------------------------------------------ the installed wheel


@pytest.mark.slow
def test_wheel_holds_every_shipped_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {f"agents/configs/{p.relative_to(ROOT / 'configs').as_posix()}"
               for p in (ROOT / "configs").rglob("*") if p.suffix in (".yaml", ".yml")}
    assert any("/train/tuned/" in n for n in shipped)
    assert not shipped - names, sorted(shipped - names)
    assert "predef_env/data/reference_returns.json" in names
    assert "agents/configs/zoo/ppo.py" in names


@pytest.mark.slow
def test_fresh_install_trains_a_tuned_config_by_name(venv, tmp_path):
    where = _run(["python", "-c", "import agents, predef_env; print(agents.__file__)"],
                 cwd=tmp_path, env=venv, what="import")
    assert Path(where.strip()).is_relative_to(Path(venv["VIRTUAL_ENV"]))  # not this checkout
    _run(["predef", "train", "--algo", "ppo", "--config", "tuned/ppo_QuantizedElectromechRL-v0",
          "--timesteps", "256", "--seed", "0", "--out", "run", "--quiet"],
         cwd=tmp_path, env=venv, what="predef train")
    assert (tmp_path / "run" / "model.zip").is_file()
    resolved = yaml.safe_load((tmp_path / "run" / "resolved_config.yaml").read_text())
    assert resolved["config_path"] == "configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml"
    assert resolved["run_config"] == "configs/tasks/QuantizedElectromechRL-v0.yaml"


@pytest.mark.slow
def test_readme_rl_snippet_runs_under_1_gib(rl_venv, tmp_path):
    (code,) = _blocks(_readme_section("RL in ten lines"), "python")
    assert code.count(".learn(100_000)") == 1
    (tmp_path / "snippet.py").write_text(code.replace(".learn(100_000)", ".learn(256)"))
    # The snippet's own peak, read inside it: VmHWM is the high-water mark of its address space
    # since exec, and RUSAGE_CHILDREN covers the ffmpeg that encodes the video. (The rusage that
    # wait4 returns here would not do: ru_maxrss survives fork and exec, so a child of this
    # pytest process starts at pytest's own resident size, over 1 GiB late in a full CI run.)
    (tmp_path / "measure.py").write_text(
        "import resource, runpy\n"
        "runpy.run_path('snippet.py', run_name='__main__')\n"
        "hwm = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM:'))\n"
        "kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss\n"
        "open('peak_kib.txt', 'w').write(str(max(hwm, kids)))\n")
    with open(tmp_path / "out.log", "w") as out:
        proc = subprocess.run(["python", "measure.py"], cwd=tmp_path, env=rl_venv, stdout=out,
                              stderr=subprocess.STDOUT, timeout=RUN_TIMEOUT_S)
    log = (tmp_path / "out.log").read_text()
    assert proc.returncode == 0, log[-4000:]
    peak = int((tmp_path / "peak_kib.txt").read_text()) * 1024  # KiB on Linux
    print(f"RL snippet peak memory {peak / 2**30:.2f} GiB")
    assert peak < SNIPPET_PEAK_LIMIT, f"peak memory {peak / 2**30:.2f} GiB"
    ret, score = (float(v) for v in log.strip().splitlines()[-1].split())
    assert math.isfinite(ret) and math.isfinite(score)
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 10_000
    imageio = pytest.importorskip("imageio.v2")  # in this checkout's dev extra, not the venv's
    with imageio.get_reader(video) as reader:
        assert 180 <= reader.count_frames() <= 201  # the capped clip, not the 4,000-step episode


@pytest.mark.slow
def test_docs_rl_zoo3_commands_run(rl_venv, tmp_path):
    """The rl_zoo3 commands of the learning page (docs/learning.md), as a wheel user types them."""
    text = (ROOT / "docs" / "learning.md").read_text()
    commands = [line for block in _blocks(text, "bash") for line in block.splitlines()
                if line.startswith("python -m rl_zoo3.")]
    assert [c.split()[2] for c in commands] == ["rl_zoo3.train", "rl_zoo3.enjoy"]
    train, enjoy = commands
    _run(f"{train} -n 256", cwd=tmp_path, env=rl_venv, what="rl_zoo3.train")
    assert list((tmp_path / "logs" / "ppo").glob("*_1/*.zip"))
    out = _run(enjoy, cwd=tmp_path, env=rl_venv, what="rl_zoo3.enjoy")
    assert "Mean reward" in out


# --------------------------------------------------------------------- what makes that work


def test_zoo_modules_serve_the_shipped_yaml():
    import importlib

    for algo in ("ppo", "sac"):
        module = importlib.import_module(f"agents.configs.zoo.{algo}")
        with open(CONFIG_DIR / "zoo" / f"{algo}.yml") as f:
            expected = yaml.safe_load(f)  # rl_zoo3's loader of a YAML --conf-file
        first = module.hyperparams
        assert first == expected and "predef_env/QuantizedElectromechRL-v0" in first
        first.clear()  # rl_zoo3 deletes keys from what it gets: the next run reads afresh
        assert module.hyperparams == expected


def test_train_configs_by_nested_name_from_another_directory(tmp_path, monkeypatch):
    from agents.learning.config import load_train_config

    monkeypatch.chdir(tmp_path)
    name = "tuned/ppo_QuantizedElectromechRL-v0"
    path = CONFIG_DIR / "train" / "tuned" / "ppo_QuantizedElectromechRL-v0.yaml"
    assert resolve_config(name, "train") == path.resolve()
    assert name in shipped_configs("train") and "ppo" in shipped_configs("train")
    cfg = load_train_config("ppo", name)
    assert cfg.config_path == path.resolve() and cfg.n_envs == 64
    assert cfg.run_config == (CONFIG_DIR / "tasks" / "QuantizedElectromechRL-v0.yaml").resolve()
    with pytest.raises(ConfigError, match=r"train config 'tuned/nope' not found.*tuned/ppo_"):
        load_train_config("ppo", "tuned/nope")
    with pytest.raises(ConfigError, match="not found"):  # nested names are per kind's folder
        resolve_config("controller/tuned", "run")


def test_install_hints_name_the_extra_as_a_wheel_user_types_it():
    checkout_only = re.compile(r"""pip install -e ["']?\.\[""")
    offenders = [f"{p.relative_to(ROOT)}:{i}" for folder in ("predef_env", "agents")
                 for p in sorted((ROOT / folder).rglob("*.py")) if not p.is_symlink()
                 and "configs" not in p.relative_to(ROOT).parts
                 for i, line in enumerate(p.read_text().splitlines(), 1) if checkout_only.search(line)]
    assert not offenders, offenders
    from predef_env.rendering import INSTALL_HINT

    assert INSTALL_HINT == 'pip install "predef-env[render]"'
