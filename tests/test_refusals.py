"""Bad input refused with a ValueError naming it (issue 28's smaller defects): seeds, reset options, complex and
huge actions, an empty --out; and a windowed env's reference tables kept within a bound over resets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import scara_gym  # noqa: F401
from scara_gym import episode


@pytest.fixture(scope="module")
def env():
    return gym.make("Scara-Track-v0").unwrapped


@pytest.fixture(scope="module")
def vec():
    return gym.make_vec("Scara-Track-v0", num_envs=2, vectorization_mode="vector_entry_point")


@pytest.mark.parametrize("seed", [-1, "abc", 1.5, True, 2**200, [0]])
def test_a_bad_seed_is_a_value_error(env, seed):
    with pytest.raises(ValueError, match="seed must be"):
        env.reset(seed=seed)


@pytest.mark.parametrize("seed", [-1, "abc", 1.5, True, 2**200, [0, -1]])
def test_a_bad_vector_seed_is_a_value_error(vec, seed):
    with pytest.raises(ValueError, match="seed must be"):
        vec.reset(seed=seed)


@pytest.mark.parametrize("options", [[1, 2], "payload_mass", 3])
def test_options_that_are_not_a_mapping(env, vec, options):
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(seed=0, options=options)
    with pytest.raises(ValueError, match="options must be a dict"):
        vec.reset(seed=0, options=options)


@pytest.mark.parametrize("action", [np.array([0.1 + 1j, 0, 0, 0]), [0.1 + 1j, 0.0, 0.0, 0.0], [10**400, 0, 0, 0]])
def test_complex_and_huge_actions_are_refused(env, vec, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be real numbers"):
        env.step(action)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="action must be real numbers"):
        vec.step(np.stack([np.asarray(action, dtype=object)] * 2))


def test_an_empty_out_is_refused(tmp_path, monkeypatch, capsys):
    from scara_evals import cli as eval_cli
    from scara_training import cli as train_cli

    monkeypatch.chdir(tmp_path)
    assert eval_cli.main(["--out", "", "--controllers", "pd_gravity", "--ik", "none", "--no-figures"]) == 1
    assert "--out must name a folder" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()
    with pytest.raises(SystemExit) as exit_:
        train_cli.parse_args(["--out", "  "])
    assert exit_.value.code == 2
    assert "--out must name a folder" in capsys.readouterr().err


def test_a_windowed_env_keeps_its_reference_tables_bounded(monkeypatch):
    monkeypatch.setattr(episode, "MAX_CACHE_BYTES", 1 << 20)  # 1 MB: each 8 s window's table is ~1.6 MB
    env = gym.make("Scara-Track-v0", window=8.0).unwrapped
    sizes = []
    for seed in range(10):
        env.reset(seed=seed)
        sizes.append(env._references.nbytes)
    newest = env.episode.reference.nbytes
    assert newest > 1 << 20 and max(sizes) <= newest * 1.01  # only the newest table is kept


@pytest.mark.parametrize("option, value", [("--seeds", "100000000"), ("--seeds", "0"), ("--workers", "100000")])
def test_counts_are_capped_before_any_job_is_built(option, value, capsys):
    from scara_evals import cli as eval_cli

    with pytest.raises(SystemExit) as exit_:
        eval_cli.parse_args(["--scenarios", "random", option, value])
    assert exit_.value.code == 2 and "must be in [1," in capsys.readouterr().err


def test_figure_names_are_distinct_and_short():
    from scara_evals.cli import _file_name

    assert _file_name("robust_eps0.001") == "robust_eps0.001"  # a plain label keeps its name
    names = {_file_name(label) for label in ("p x", "p_x", "p/x", "p:x")}
    assert len(names) == 4
    long_label = "a" * 245 + "/b"
    assert len(_file_name(long_label).encode()) <= 89 and _file_name(long_label) != _file_name("a" * 245 + "/c")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A result folder written by scara-eval (the cheapest run: one IK algorithm)."""
    from scara_evals import cli as eval_cli

    out = tmp_path_factory.mktemp("r") / "res"
    assert eval_cli.main(["--controllers", "none", "--ik", "clik_inverse", "--no-figures", "--quiet",
                          "--out", str(out)]) == 0
    return out


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst, symlinks=True)
    return dst


def test_force_replaces_a_run_folder_as_it_was_written(result, tmp_path):
    from scara_evals.output import refusal_to_replace

    assert refusal_to_replace(result) is None
    assert (result / ".scara-eval-result").is_file()


def test_force_refuses_a_folder_holding_a_users_files(result, tmp_path):
    import shutil

    from scara_evals.output import refusal_to_replace

    (result / "my notes.txt").write_text("keep me")
    try:
        assert "holds files scara-eval did not write (my notes.txt)" in refusal_to_replace(result)
    finally:
        (result / "my notes.txt").unlink()
    (result / "sub").mkdir()
    (result / "sub" / "x").write_text("")
    try:
        assert "sub/x" in refusal_to_replace(result)
    finally:
        shutil.rmtree(result / "sub")


def test_force_refuses_a_copied_or_linked_marker(result, tmp_path):
    from scara_evals.output import MARKER, refusal_to_replace

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    (mine / MARKER).write_bytes((result / MARKER).read_bytes())  # a copied marker
    assert "written for" in refusal_to_replace(mine)
    (mine / MARKER).unlink()
    (mine / MARKER).symlink_to(result / MARKER)  # a link to another result's marker
    assert "marker (a regular file)" in refusal_to_replace(mine)
    copy = _copy(result, tmp_path / "copy")  # a whole result copied elsewhere: its marker names the original
    assert "written for" in refusal_to_replace(copy)


def test_force_refuses_before_any_work(result, tmp_path, monkeypatch, capsys):
    from scara_evals import cli as eval_cli

    (result / "notes.md").write_text("mine")
    monkeypatch.setattr(eval_cli, "run_jobs", lambda *a, **k: pytest.fail("a job ran"))
    try:
        assert eval_cli.main(["--controllers", "none", "--ik", "clik_inverse", "--no-figures", "--quiet",
                              "--out", str(result), "--force"]) == 1
        assert "holds files scara-eval did not write (notes.md)" in capsys.readouterr().err
        assert (result / "notes.md").read_text() == "mine"
    finally:
        (result / "notes.md").unlink()


def test_force_refuses_a_mount_point(result, monkeypatch):
    import os

    from scara_evals import output

    real = os.path.ismount
    monkeypatch.setattr(output.os.path, "ismount", lambda p: os.fspath(p) == os.fspath(result) or real(p))
    assert "is a mount point" in output.refusal_to_replace(result)


def _ik_run(out, *more):
    from scara_evals import cli as eval_cli

    return eval_cli.main(["--controllers", "none", "--ik", "clik_inverse", "--no-figures", "--quiet", "--out",
                          str(out), *more])


def test_a_replace_killed_between_its_renames_restores_the_previous_result(tmp_path, capsys):
    out = tmp_path / "res"
    assert _ik_run(out) == 0
    before = (out / "metrics.json").read_bytes()
    parked = tmp_path / ".res.replaced-99999"
    out.rename(parked)  # what commit() does first; the kill came before the new result took the name
    assert _ik_run(out) == 1  # without --force: the previous result is back, and not overwritten
    assert (out / "metrics.json").read_bytes() == before and not parked.exists()
    assert _ik_run(out, "--force") == 0
    assert not list(tmp_path.glob(".res.replaced-*"))


def test_a_replace_killed_before_removing_the_old_result_is_cleaned_up(tmp_path, capsys):
    import shutil

    out = tmp_path / "res"
    assert _ik_run(out) == 0
    parked = tmp_path / ".res.replaced-99999"
    shutil.copytree(out, parked)  # the old result, renamed aside; the kill came before its removal
    foreign = tmp_path / ".res.replaced-11111"
    foreign.mkdir()
    (foreign / "mine.txt").write_text("not scara-eval's")  # no marker for res: not touched
    assert _ik_run(out, "--force") == 0
    err = capsys.readouterr().err
    assert not parked.exists() and f"removed {parked}" in err
    assert (foreign / "mine.txt").read_text() == "not scara-eval's"


def test_the_export_tool_unpickles_nothing_without_the_flag(tmp_path, malicious, capsys):
    import json
    import shutil

    import scara_policies
    from scara_training import export

    folder = shutil.copytree(scara_policies.SHIPPED["residual-id"], tmp_path / "crafted")
    malicious.sb3_zip(folder / "model.zip", tmp_path / "evil.zip")
    shutil.move(tmp_path / "evil.zip", folder / "model.zip")
    before = json.loads((folder / "policy.json").read_text())
    assert export.main([str(folder)]) == 1
    err = capsys.readouterr().err
    assert "is a pickle" in err and "--trust-pickle" in err
    assert not malicious.marker.exists() and json.loads((folder / "policy.json").read_text()) == before


def test_a_full_disk_at_claim_leaves_no_lock_file(tmp_path, monkeypatch):
    import errno
    import os

    from scara_evals import output

    real_write = os.write

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    lock = output.FileLock(tmp_path / ".x.lock")
    monkeypatch.setattr(output.os, "write", full)
    with pytest.raises(OSError, match="No space left"):
        lock.acquire()
    monkeypatch.setattr(output.os, "write", real_write)
    assert not (tmp_path / ".x.lock").exists() and lock.fd is None


def test_an_env_pickled_mid_episode_with_pick_place_and_a_pulse_steps_on_as_the_original():
    import pickle

    env = gym.make("Scara-Track-v0", pick_place=(3, 13), force_pulse=(0.05, 0.1, (40.0, 0.0, -40.0)),
                   control_dt=0.01).unwrapped
    env.reset(seed=0)
    for _ in range(4):
        env.step(np.zeros(4, np.float32))
    twin = pickle.loads(pickle.dumps(env))
    for _ in range(20):  # through the pulse
        a, b = env.step(np.full(4, 0.01, np.float32)), twin.step(np.full(4, 0.01, np.float32))
        assert np.array_equal(a[0], b[0]) and a[1] == b[1]


@pytest.mark.parametrize("text, match", [
    ("[search]\nhistory = { uniform = [0, 4] }\n", r"\[search\] history: a uniform draws any number in \[lo, hi\], "
                                                   r"but history is an integer and must be in \[0, 50\]"),
    ("[search]\nlearning_rate = { loguniform = [1e-4, 1e-3] }\n[tune]\ncpus_per_trial = inf\n", "cpus_per_trial"),
    ("[search]\nlearning_rate = { loguniform = [1e-4, 1e-3] }\n[tune]\nsamples = 100000000\n", "samples"),
])
def test_a_search_space_is_checked_for_what_it_draws(tmp_path, text, match):
    from scara_training.tune.space import read_space

    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(ValueError, match=match):
        read_space(tmp_path / "s.toml")


@pytest.mark.slow  # needs the ray extra, which `make test-all` installs
@pytest.mark.parametrize("address, match", [("127.0.0.1:1", "nothing answers there within 10 s"),
                                            ("ray://127.0.0.1:1", "nothing answers there"),
                                            ("no-port", "an address is HOST:PORT")])
def test_a_ray_cluster_that_cannot_be_joined_fails_before_any_work(address, match, tmp_path, capsys):
    from scara_evals import cli as eval_cli

    with pytest.raises(SystemExit) as exit_:
        eval_cli.main(["--ray", address, "--controllers", "pd_gravity", "--ik", "none", "--out",
                       str(tmp_path / "r")])
    assert exit_.value.code == 2 and match in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow  # needs the ray extra
def test_a_listening_port_passes_the_probe():
    import socket

    from scara_evals.ray_cluster import require_ray

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        require_ray("--ray", f"127.0.0.1:{server.getsockname()[1]}")  # no InputError
