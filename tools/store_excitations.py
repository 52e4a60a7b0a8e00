"""Write scara_baselines/identification/designs.json: the excitation designs of the shipped identifications (the
robot without payload at seed 0, as `scara-eval`'s learned baselines and `make identification` identify it), so that
every machine identifies the same model (scara_baselines.identification.excitation, "Stored designs").

The fitted excitation (seed 0, every drive preset: the nominal model and the start are the same) is taken from
docs/identification_industrial.json, the design every shipped number was built on; the held-out one (seed 0 +
HELD_OUT_SEED) is designed here. `python tools/store_excitations.py` (rewrites the file whole, atomically).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    from scara_baselines.identification import excitation, pipeline
    from scara_evals.learned import SEED, identify_kwargs

    report = json.loads((ROOT / "docs" / "identification_industrial.json").read_text())["excitation"]
    q0, nominal = pipeline.start(identify_kwargs("industrial"), SEED)
    if not np.array_equal(np.asarray(report["q0"]), q0):
        raise SystemExit("store_excitations: the report's start is not the env's: run `make identification` first")
    defaults = {"base_frequency": 0.1, "harmonics": 5, "limits": excitation.Limits(), "samples": 100, "starts": 2,
                "iterations": 100}
    held = excitation.design(nominal, q0, seed=SEED + pipeline.HELD_OUT_SEED, stored=False, **defaults)
    designs = {}
    for seed, (a, b), origin in ((SEED, (report["a"], report["b"]), "docs/identification_industrial.json"),
                                 (SEED + pipeline.HELD_OUT_SEED, (held.a.tolist(), held.b.tolist()), "designed")):
        key = excitation.design_key(nominal, q0, seed, **defaults)
        designs[key] = {"seed": seed, "a": a, "b": b, "from": origin}
    tmp = excitation.STORE.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"designs": designs}, indent=1) + "\n")
    tmp.replace(excitation.STORE)
    print(f"store_excitations: {len(designs)} designs into {excitation.STORE.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
