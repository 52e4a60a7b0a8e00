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
