"""A real install: the wheel in a fresh venv, core only and then with ``[train]``, finds and evaluates the shipped
policy; a core install says which extra a command needs instead of a traceback; the distribution's top-level import
names are the project's own; Gymnasium's ``RecordVideo`` works with the ``plots`` extra."""

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tests.test_packaging import _source_copy

ROOT = Path(__file__).resolve().parents[1]
TORCH = "torch==2.13.0"  # the CPU build this machine kind keeps on disk (the Makefile's TORCH)
QUICK = ["--ik", "none", "--no-figures", "--quiet", "--workers", "1"]


def _run(cmd: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(cmd, cwd=cwd, env={**env, "MUJOCO_GL": "egl"}, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = _source_copy(tmp / "src")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp)], check=True, cwd=tmp, capture_output=True)
    (built,) = tmp.glob("*.whl")
    return built


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory, wheel) -> Path:
    """A venv with the wheel and its core dependencies only."""
    folder = tmp_path_factory.mktemp("venv") / "v"
    venv.create(folder, with_pip=True)
    res = _run([str(folder / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                str(wheel)], cwd=folder)
    assert res.returncode == 0, res.stderr[-2000:]
    return folder


@pytest.mark.slow  # wheel install
def test_the_distribution_claims_only_the_projects_own_import_names(wheel):
    top = {n.split("/")[0] for n in zipfile.ZipFile(wheel).namelist() if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"scara_gym", "scara_baselines", "scara_evals", "scara_policies", "scara_training"}
    assert "scara_training/hyperparams/sac.yml" in zipfile.ZipFile(wheel).namelist()


@pytest.mark.slow  # wheel install
def test_a_core_install_evaluates_the_shipped_policy_and_names_the_extras_it_lacks(fresh_venv, tmp_path):
    bin_ = fresh_venv / "bin"
    check = _run([str(bin_ / "python"), "-c", "import scara_gym, sys; print(scara_gym.__file__); "
                  "import importlib.util as u; print(u.find_spec('torch'), u.find_spec('matplotlib'))"], tmp_path)
    assert str(fresh_venv) in check.stdout and "None None" in check.stdout, check.stdout + check.stderr
    res = _run([str(bin_ / "scara-eval"), "--controllers", "residual-id", *QUICK, "--out", "ev"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = json.loads((tmp_path / "ev" / "metrics.json").read_text())["scenarios"]["report"]
    assert [r["name"] for r in rows] == ["residual-id"] and rows[0]["pos_rms_mm"] < 0.1
    figures = _run([str(bin_ / "scara-eval"), "--controllers", "pd_gravity", "--ik", "none", "--out", "f"], tmp_path)
    assert figures.returncode == 0 and "figures skipped" in figures.stderr, figures.stderr[-2000:]
    assert "pip install 'scara-gym[plots]'" in figures.stderr and "Traceback" not in figures.stderr
    assert (tmp_path / "f" / "metrics.json").is_file() and not list((tmp_path / "f").glob("*.png"))
    train = _run([str(bin_ / "scara-train"), "--out", "run", "--steps", "10"], tmp_path)
    assert train.returncode == 1 and "pip install 'scara-gym[train]'" in train.stderr
    assert "Traceback" not in train.stderr and not (tmp_path / "run").exists()


@pytest.mark.slow  # wheel install
def test_with_the_train_extra_the_commands_work_from_the_installed_package(fresh_venv, wheel, tmp_path):
    py = str(fresh_venv / "bin" / "python")
    for spec in ([TORCH], [f"{wheel}[train]"]):
        res = _run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check", *spec], tmp_path)
        assert res.returncode == 0, res.stderr[-2000:]
    res = _run([str(fresh_venv / "bin" / "scara-eval"), "--controllers", "residual-id,inverse_dynamics", *QUICK,
                "--out", "ev"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    names = [r["name"] for r in json.loads((tmp_path / "ev" / "metrics.json").read_text())["scenarios"]["report"]]
    assert sorted(names) == ["inverse_dynamics", "residual-id"]
    tiny = ["--steps", "60", "--learning-starts", "20", "--eval-every", "60", "--checkpoint-every", "60",
            "--quick-eval", "--no-progress"]
    train = _run([str(fresh_venv / "bin" / "scara-train"), "--out", "run", *tiny], tmp_path)
    assert train.returncode == 0, train.stderr[-2000:]
    assert (tmp_path / "run" / "policy.json").is_file()


def test_gymnasiums_record_video_writes_an_mp4_with_the_plots_extra(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("Scara-Track-v0", render_mode="rgb_array", control_dt=0.04, window=1.0, width=160,
                               height=120), str(tmp_path), episode_trigger=lambda _: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(5):  # zero torque: the arm sags, within the 0.1 m error bound for these steps
        assert not any(env.step(np.zeros(4, np.float32))[2:4])
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    assert video.stat().st_size > 1000
