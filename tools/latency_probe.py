"""Which torque delays a policy or controller holds on the `latency` scenario's path and payload, for
docs/training.md (the shipped seeds and their adaptive base hold 1-3 ms; seed 0 and the base diverge at 4 ms).

Run: .venv/bin/python tools/latency_probe.py [--delays-ms 1,2,3] [--drive industrial] [FOLDER_OR_CONTROLLER ...]
"""

import argparse
from pathlib import Path

import scara_baselines
import scara_policies
from scara_evals.learned import gains_for, policy_loader
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout
from scara_evals.scenarios import SCENARIOS
from scara_policies.loading import load_policy


def _runner(name: str, scenario: dict):
    """(policy or controller, the env kwargs it runs with in ``scenario``: a learned base or baseline is given the
    model identified on the scenario's robot). A path is loaded as scara-eval's --policy is, without
    --trust-pickle: a policy folder only (an SB3 zip or an RL Zoo run is refused, naming its pickle)."""
    if Path(name).exists():
        return load_policy(name, base_kwargs=policy_loader(scenario))
    return scara_baselines.make(name, **gains_for(name, scenario)), {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--delays-ms", default="1,2,3")
    parser.add_argument("--drive", default="ideal", help="the robot's drive preset (the latency scenario's: ideal)")
    parser.add_argument("runs", nargs="*", default=["adaptive", *map(str, scara_policies.SEEDS)])
    args = parser.parse_args()
    delays = [int(d) for d in args.delays_ms.split(",")]
    scenario = {k: v for k, v in SCENARIOS["latency"].env.items() if k != "torque_delay"}
    if args.drive != "ideal":
        scenario["drive"] = args.drive
    for name in args.runs:
        runner, kwargs = _runner(name, scenario)
        for d in delays:
            m = metrics(rollout(runner, seed=0, name=name, **{**scenario, **kwargs, "torque_delay": d / 1000}))
            end = f"{m['termination']} at {m['duration_s']:.2f} s" if m["termination"] else "ok"
            print(f"{name}  {d} ms  RMS {m['pos_rms_mm']:.4f} mm  saturated {m['saturation_fraction']:.1%}  {end}",
                  flush=True)


if __name__ == "__main__":
    main()
