"""Generated tables in docs/: each ``<!-- name -->…<!-- /name -->`` block is rewritten from the code.

``python tools/doc_tables.py`` (``make docs``) rewrites them; ``tests/test_docs.py`` fails when one is stale.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _manipulability() -> str:
    from scara_gym.manipulability import report_table

    return report_table()


GENERATORS: dict[str, Callable[[], str]] = {
    "manipulability-table": _manipulability,
}


def render(text: str) -> str:
    """``text`` with every known generated block replaced by the current output of its generator."""
    for name, gen in GENERATORS.items():
        pattern = re.compile(rf"(<!-- {re.escape(name)} -->\n)(.*?)(<!-- /{re.escape(name)} -->)", re.S)
        text = pattern.sub(lambda m, g=gen: m.group(1) + g().rstrip("\n") + "\n" + m.group(3), text)
    return text


def doc_files() -> list[Path]:
    return sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def main() -> int:
    for path in doc_files():
        old = path.read_text()
        new = render(old)
        if new != old:
            path.write_text(new)
            print(f"updated {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
