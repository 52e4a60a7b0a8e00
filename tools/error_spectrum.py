"""How slow the adaptive controller's error is on the benchmark's random paths, for docs/training.md: the share of
the tracking error's power below 1 Hz, and its RMS over the first tenth of the path against the last 70 %.

Run: .venv/bin/python tools/error_spectrum.py [--seeds 20] [--controller adaptive]
"""

import argparse

import numpy as np

import scara_baselines
from scara_evals.rollout import rollout_batch
from scara_evals.scenarios import SCENARIOS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--controller", default="adaptive")
    args = parser.parse_args()
    logs = rollout_batch(scara_baselines.make(args.controller), list(range(args.seeds)), args.controller,
                         **SCENARIOS["random"].env)
    below, first, last = [], [], []
    for log in logs:
        e = log.error[1:, :3]
        power = np.abs(np.fft.rfft(e, axis=0)) ** 2
        f = np.fft.rfftfreq(len(e), log.control_dt)
        below.append(power[f < 1.0].sum() / power.sum())
        norm = np.linalg.norm(e, axis=1)
        first.append(np.sqrt(np.mean(norm[:len(norm) // 10] ** 2)))
        last.append(np.sqrt(np.mean(norm[int(0.3 * len(norm)):] ** 2)))
    print(f"power below 1 Hz: median {np.median(below):.1%}, worst path {np.min(below):.1%}")
    print(f"RMS over the first tenth {1e3 * np.median(first):.4f} mm, over the last 70 % {1e3 * np.median(last):.4f} mm"
          " (medians)")


if __name__ == "__main__":
    main()
