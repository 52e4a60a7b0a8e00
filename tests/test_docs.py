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
