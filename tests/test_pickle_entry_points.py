"""One rule for pickles, every entry point (issue 28): a crafted pickle — an SB3 zip, or an RL Zoo run folder whose
model and VecNormalize statistics are crafted — given to each command that can unpickle is refused without
``--trust-pickle``, naming the pickle, and its payload never runs (its marker file is never written).

The crafted files are conftest's ``Malicious`` ones. Elsewhere: scara-eval's SB3 zip and run folder with the flag
(tests/test_eval_cli.py), a crafted checkpoint through ``--resume`` (tests/test_training.py), the export tool's run
folder (tests/test_refusals.py). Here every entry point meets both forms.
"""

from __future__ import annotations

import pickle
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from scara_evals import cli as eval_cli
from scara_policies.loading import load_model
from scara_training import cli as train_cli
from scara_training import export
from scara_training.tune import cli as tune_cli
from tests.test_eval_cli import _tiny_sb3_model
from tests.test_sidecar import ZOO_ARGS, ZOO_CONFIG

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import latency_probe  # noqa: E402

ENV = "Scara-Residual-v0"


@pytest.fixture(scope="module")
def clean_zip(tmp_path_factory) -> Path:
    """A real SB3 model file (PPO, 8 units), the base of the crafted ones."""
    return _tiny_sb3_model(tmp_path_factory.mktemp("sb3") / "ppo.zip")


def _sb3_form(malicious, clean_zip: Path, tmp_path: Path) -> tuple[Path, list[str]]:
    """A crafted SB3 zip: (it, the pickles a refusal must name)."""
    evil = malicious.sb3_zip(clean_zip, tmp_path / "evil.zip")
    return evil, [evil.name]


def _zoo_form(malicious, clean_zip: Path, tmp_path: Path) -> tuple[Path, list[str]]:
    """A crafted RL Zoo run folder (rl_zoo3's layout, normalize on): its final model and its vecnormalize.pkl both
    carry the payload."""
    run = tmp_path / "sac" / f"{ENV}_1"
    (run / ENV).mkdir(parents=True)
    (run / ENV / "args.yml").write_text(ZOO_ARGS)
    (run / ENV / "config.yml").write_text(ZOO_CONFIG.format(normalize="true"))
    malicious.sb3_zip(clean_zip, run / f"{ENV}.zip")
    (run / ENV / "vecnormalize.pkl").write_bytes(malicious.pickle())
    return run, [f"{ENV}.zip"]


FORMS = {"sb3-zip": _sb3_form, "zoo-run": _zoo_form}


def _as_run_folder(path: Path, tmp_path: Path) -> Path:
    """The export tool takes a folder: a crafted zip as a run folder's model.zip beside its config.json."""
    if path.is_dir():
        return path
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "config.json").write_text('{"algo": "ppo"}')
    shutil.copyfile(path, folder / "model.zip")
    return folder


def _eval(path: Path, tmp_path: Path, capsys) -> str:
    out = tmp_path / "out"
    argv = ["--controllers", "none", "--ik", "none", "--workers", "1", "--quiet", "--no-figures", "--policy",
            str(path), "--out", str(out)] + ([] if path.is_dir() else ["--env-id", "Scara-Track-v0"])
    assert eval_cli.main(argv) == 1
    assert not out.exists()
    return capsys.readouterr().err


def _train_init(path: Path, tmp_path: Path, capsys) -> str:
    out = tmp_path / "out"
    assert train_cli.main(["--out", str(out), "--init", str(path), "--steps", "10", "--no-progress"]) == 1
    assert not out.exists()
    return capsys.readouterr().err


def _train_resume(path: Path, tmp_path: Path, capsys) -> str:
    """--resume takes a run folder its own scara-train signed: a crafted one is refused before anything is read
    (a crafted checkpoint inside a real run: tests/test_training.py)."""
    folder = _as_run_folder(path, tmp_path)
    assert train_cli.main(["--out", str(folder), "--resume", "--no-progress"]) == 1
    return capsys.readouterr().err


def _export(path: Path, tmp_path: Path, capsys) -> str:
    folder = _as_run_folder(path, tmp_path)
    assert export.main([str(folder)]) == 1
    assert not (folder / "policy.json").exists()
    return capsys.readouterr().err


def _tune(path: Path, tmp_path: Path, capsys, monkeypatch=None) -> str:
    space = tmp_path / "space.toml"
    space.write_text(f'[train]\nsteps = 160\neval_every = 80\ninit = "{path}"\n'
                     "[search]\nlearning_rate = { loguniform = [1e-4, 1e-2] }\n")
    out = tmp_path / "out"
    assert tune_cli.main(["--space", str(space), "--out", str(out)]) == 1
    assert not out.exists()
    return capsys.readouterr().err


def _latency_probe(path: Path, tmp_path: Path, capsys) -> str:
    with pytest.raises(ValueError) as refused:
        latency_probe._runner(str(path), {})
    return str(refused.value)


#: entry point → a call that gives it the crafted path and returns its message (asserting it refused)
ENTRY_POINTS: dict[str, Callable[..., str]] = {
    "scara-eval --policy": _eval,
    "scara-train --init": _train_init,
    "scara-train --resume": _train_resume,
    "python -m scara_training.export": _export,
    "scara-tune [train] init": _tune,
    "tools/latency_probe.py": _latency_probe,
}


#: the entry points that take a folder only (the crafted zip as its model.zip), and those that load a whole zoo run
FOLDERS_ONLY = ("scara-train --resume", "python -m scara_training.export")
WHOLE_ZOO_RUN = ("scara-eval --policy", "python -m scara_training.export", "tools/latency_probe.py")


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_a_crafted_pickle_is_refused_unread_naming_it(entry, form, clean_zip, malicious, tmp_path, capsys,
                                                      monkeypatch):
    monkeypatch.setattr(tune_cli, "connected", lambda *a: pytest.fail("Ray was started"))
    path, pickles = FORMS[form](malicious, clean_zip, tmp_path)
    if entry in FOLDERS_ONLY and form == "sb3-zip":
        pickles = ["model.zip"]  # (the zip as a run folder's model)
    if entry in WHOLE_ZOO_RUN and form == "zoo-run":
        pickles += [f"{ENV}/vecnormalize.pkl"]  # (what a policy's load reads besides: the statistics)
    message = ENTRY_POINTS[entry](path, tmp_path, capsys)
    assert not malicious.marker.exists(), message
    if entry == "scara-train --resume":  # no pickle of it is ever looked at: it is no run folder
        assert "is not a resumable run folder: no state.json" in message, message
    else:
        assert all(name in message for name in pickles) and "pickle" in message and "--trust-pickle" in message, \
            message


@pytest.mark.parametrize("form", FORMS)
def test_the_crafted_files_do_run_their_payload_when_unpickled(form, clean_zip, malicious, tmp_path):
    """The oracle that makes the refusals mean something: each crafted file writes the marker when loaded."""
    path, _ = FORMS[form](malicious, clean_zip, tmp_path)
    files = [path / f"{ENV}.zip", path / ENV / "vecnormalize.pkl"] if path.is_dir() else [path]
    for f in files:
        malicious.marker.unlink(missing_ok=True)
        if f.suffix == ".pkl":
            pickle.loads(f.read_bytes())  # noqa: S301 - the test's own crafted file
        else:
            load_model(f, "ppo")
        assert malicious.marker.read_text() == "this pickle ran code"


def test_scara_tune_with_trust_pickle_passes_the_init_on_to_its_trials(clean_zip, malicious, tmp_path):
    """With --trust-pickle the search is read (nothing is unpickled yet: the trials load the model)."""
    from scara_training.tune.space import read_space

    evil, _ = _sb3_form(malicious, clean_zip, tmp_path)
    space = tmp_path / "space.toml"
    space.write_text(f'[train]\ninit = "{evil}"\n[search]\nlearning_rate = {{ loguniform = [1e-4, 1e-2] }}\n')
    read = read_space(space, trust_pickle=True)
    assert read.trust_pickle and read.config({"learning_rate": 1e-3}).init == str(evil)
    assert not malicious.marker.exists()
    with pytest.raises(ValueError, match=rf"\[train\] init: --init {evil} is an SB3 \.zip: its model {evil} is a "
                                         "pickle"):
        read_space(space)


def test_scara_train_seeds_passes_trust_pickle_on_to_each_seed(clean_zip, malicious, tmp_path, capsys):
    """``--seeds`` with ``--init ZIP``: refused naming it without the flag; with it, each seed's training loads the
    zip (the payload runs: the path the flag opens; the PPO zip then fails as a SAC model, exit 1)."""
    evil, _ = _sb3_form(malicious, clean_zip, tmp_path)
    argv = ["--seeds", "0", "--out", str(tmp_path / "runs"), "--init", str(evil), "--steps", "10", "--no-progress"]
    assert train_cli.main(argv) == 1
    assert f"its model {evil} is a pickle" in capsys.readouterr().err and not malicious.marker.exists()
    train_cli.main([*argv, "--trust-pickle"])
    assert malicious.marker.read_text() == "this pickle ran code"
