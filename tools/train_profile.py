"""`make train` on a fresh clone of this repository's HEAD: its wall time and the session's profile (summary.json's
``profile_s``) and settings, then `make train-check`'s verdict on the run (tools/train_check.py: the fresh run
against the shipped seeds' range on the held-out paths), into docs/train_profile.json, which feeds the train-profile
table of docs/training.md. Time it alone on the machine: anything beside it is in the numbers.

Run: .venv/bin/python tools/train_profile.py   (or `make train-profile`; the clone is removed afterwards)
"""

import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "train_profile.json"
#: The run's settings the table's words need (config.json of the run).
SETTINGS = ("base", "steps", "eval_every", "eval_at_start", "eval_paths", "eval_torque_delay", "train_torque_delay")


def _cpu() -> str:
    try:
        names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                 if line.startswith("model name")]
    except OSError:
        names = []
    return f"{len(names) or os.cpu_count()} x {names[0] if names else platform.processor() or 'unknown CPU'}"


def main() -> int:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout.strip()
    clone = Path(tempfile.mkdtemp(prefix="scara-train-profile-"))
    try:
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        start = time.perf_counter()
        subprocess.run(["make", "train"], cwd=clone, check=True)
        wall = time.perf_counter() - start
        run = clone / "runs" / "residual-drive"
        summary = json.loads((run / "summary.json").read_text())
        config = json.loads((run / "config.json").read_text())
        check_file = clone / "train-check.json"
        subprocess.run([str(clone / ".venv" / "bin" / "python"), "tools/train_check.py", "runs/residual-drive",
                        "--json", str(check_file)], cwd=clone, check=False)
        check = json.loads(check_file.read_text())
    finally:
        shutil.rmtree(clone)  # the clone this tool made, nothing else
    record = {
        "what": f"`make train` on a fresh clone of {commit}, {_cpu()}, {time.strftime('%Y-%m-%d')}: the wall time "
                "includes the clone's own venv, built first by the same make",
        "commit": commit,
        "make_train_wall_s": round(wall, 1),
        "settings": {k: config.get(k) for k in SETTINGS},
        "summary": summary,
        "check": check,
    }
    tmp = OUT.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(tmp, OUT)  # never a half-written record
    print(f"{OUT.relative_to(ROOT)}: make train {wall:.0f} s wall, the session {summary['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
