import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the first `import mujoco`

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from scara_gym.params import ScaraParams  # noqa: E402


def random_states(params: ScaraParams, n: int, seed: int = 0, margin: float = 0.05):
    """n random (q, q̇, q̈/τ-scale) states strictly inside the joint ranges."""
    rng = np.random.default_rng(seed)
    lo, hi = params.lower, params.upper
    span = hi - lo
    for _ in range(n):
        q = rng.uniform(lo + margin * span, hi - margin * span)
        yield q, rng.normal(scale=[1.5, 2.0, 0.5, 3.0]), rng.normal(scale=[3.0, 4.0, 2.0, 5.0])


@pytest.fixture(params=[0.0, 3.0], ids=["no-payload", "payload-3kg"])
def params(request) -> ScaraParams:
    return ScaraParams().with_payload(request.param)
