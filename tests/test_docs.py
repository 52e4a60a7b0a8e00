"""docs/ and README are kept true by the code: every generated block equals what the code prints now."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import doc_tables  # noqa: E402


def test_generated_doc_blocks_are_current():
    stale = [p.name for p in doc_tables.doc_files() if doc_tables.render(p.read_text()) != p.read_text()]
    assert not stale, f"run `make docs`: stale generated tables in {stale}"


def test_every_generator_is_used_somewhere():
    text = "".join(p.read_text() for p in doc_tables.doc_files())
    unused = [name for name in doc_tables.GENERATORS if f"<!-- {name} -->" not in text]
    assert not unused


def test_every_env_kwarg_is_documented():
    import inspect

    from scara_gym.env import KWARG_DOCS, ScaraTrackEnv

    names = [n for n in inspect.signature(ScaraTrackEnv.__init__).parameters if n != "self"]
    assert sorted(names) == sorted(KWARG_DOCS)


def test_the_results_readme_shows_are_in_the_repository():
    """The README's results table is generated from a committed file (not from an ignored results/ folder)."""
    import subprocess

    rel = doc_tables.RESULTS.relative_to(doc_tables.ROOT)
    tracked = subprocess.run(["git", "ls-files", "--error-unmatch", str(rel)], cwd=doc_tables.ROOT,
                             capture_output=True).returncode == 0
    ignored = subprocess.run(["git", "check-ignore", "-q", str(rel)], cwd=doc_tables.ROOT).returncode == 0
    assert doc_tables.RESULTS.is_file() and not ignored and (tracked or not (doc_tables.ROOT / ".git").exists())


def test_every_registered_env_id_has_a_version_history():
    """CHANGELOG.md has a section per id that `import scara_gym` registers (what changed under it since v0)."""
    import gymnasium as gym

    import scara_gym  # noqa: F401

    ids = sorted(i for i, spec in gym.registry.items() if str(spec.entry_point).startswith("scara_"))
    changelog = (doc_tables.ROOT / "CHANGELOG.md").read_text()
    assert ids and [i for i in ids if f"### `{i}`" not in changelog] == []
    assert "CHANGELOG.md" in (doc_tables.ROOT / "README.md").read_text()


def test_the_license_file_is_the_one_pyproject_names():
    import tomllib

    project = tomllib.loads((doc_tables.ROOT / "pyproject.toml").read_text())["project"]
    text = (doc_tables.ROOT / "LICENSE").read_text()
    assert project["license"] == {"text": "MIT"} and text.startswith("MIT License")
    assert "Copyright (c) 2026 the scara-gym authors" in text


def test_the_drive_methods_numbers_in_the_readme_and_training_docs_are_the_benchmarks():
    """The figures the text quotes about residual-drive (README, docs/training.md) read from make
    benchmark-learned's metrics (docs/learned_metrics.json) and the ILC record (docs/ilc_industrial.json)."""
    import json

    import numpy as np

    root = Path(__file__).resolve().parents[1]
    data = json.loads((root / "docs" / "learned_metrics.json").read_text())
    stats = data["statistics"]["random_industrial"]["methods"]
    mine, base = stats["residual-drive"]["iqm"], stats["computed_torque_integral_identified"]["iqm"]
    readme, training = (root / "README.md").read_text(), (root / "docs" / "training.md").read_text()
    assert f"IQM of {mine:.2f} mm against {base:.2f} mm" in readme
    assert f"IQM is {mine:.2f} mm. That is {mine / base:.2f}×" in training and f"({base:.2f} mm)" in training

    def mean(scenario: str, name: str) -> float:
        return float(np.mean([m["pos_rms_mm"] for m in data["scenarios"][scenario]
                              if (m.get("method") or m["name"]) == name]))

    base_rms = {m["seed"]: m["pos_rms_mm"] for m in data["scenarios"]["random"]
                if m["name"] == "computed_torque_integral_identified"}
    ratios = [m["pos_rms_mm"] / base_rms[m["seed"]] for m in data["scenarios"]["random"]
              if m.get("method") == "residual-drive"]
    assert len(ratios) == 100 and all(m.get("commission_gain") == 0.0 for m in data["scenarios"]["random"]
                                      if m.get("method") == "residual-drive")
    assert f"median ratio to the base {np.median(ratios):.3f}" in readme
    assert f"median ratio to the base {np.median(ratios):.3f} on the 20 held-out paths" in training
    ideal = json.loads((root / "docs" / "drive_curves.json").read_text())["drives"]["ideal"]
    rise = f"from its base's {ideal[0]['iqm']:.3f} mm to {ideal[-1]['iqm']:.3f} mm"
    assert ideal[0]["steps"] == 0 and rise in readme and rise in training
    ilc = json.loads((root / "docs" / "ilc_industrial.json").read_text())
    assert f"{ilc['tool']['trials'][-1]['rms_mm']:.3f} mm after 11 trials" in training
    assert len(ilc["tool"]["trials"]) == 11 and f"{ilc['tool']['trials'][-1]['robot_time_s']:.0f} s" in training
