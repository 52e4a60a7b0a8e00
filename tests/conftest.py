import os
import re
from pathlib import Path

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


#: The path file of docs/evals.md ("Bring your own path"), as written there: two 1.5 s segments and the 5 s hold, an
#: 8 s episode for the tests whose property does not need the report's 45 s path.
DOCS_PATH_FILE = re.search(r"```toml\n(.*?)```", (Path(__file__).resolve().parents[1] / "docs" / "evals.md").read_text()
                           .split("## Bring your own path", 1)[1], re.S).group(1)


@pytest.fixture
def short_path(tmp_path) -> str:
    """The docs' path file written into ``tmp_path``: its path, for ``scara-eval --path``."""
    path = tmp_path / "short_path.toml"
    path.write_text(DOCS_PATH_FILE)
    return str(path)


@pytest.fixture(params=[0.0, 3.0], ids=["no-payload", "payload-3kg"])
def params(request) -> ScaraParams:
    return ScaraParams().with_payload(request.param)


class Malicious:
    """Pickles that write ``marker`` when they are unpickled (what a crafted model.zip or replay buffer does)."""

    def __init__(self, marker) -> None:
        self.marker = marker

    def __reduce__(self):
        import pathlib

        return pathlib.Path.write_text, (pathlib.Path(self.marker), "this pickle ran code")

    def pickle(self) -> bytes:
        import pickle

        return pickle.dumps(self)

    def sb3_zip(self, source, dest):
        """A copy of the real SB3 model file ``source`` whose ``data`` carries this pickle as one more serialized
        attribute: SB3's load (``json_to_data``: cloudpickle of every ":serialized:" entry) runs it, then loads the
        model as usual."""
        import base64
        import json
        import zipfile

        with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w") as zout:
            for item in zin.infolist():
                content = zin.read(item.filename)
                if item.filename == "data":
                    data = json.loads(content)
                    data["scara_marker"] = {":serialized:": base64.b64encode(self.pickle()).decode()}
                    content = json.dumps(data).encode()
                zout.writestr(item, content)
        return dest


@pytest.fixture
def malicious(tmp_path) -> Malicious:
    """A pickle payload whose marker file (``.marker``) exists only if something unpickled it."""
    return Malicious(tmp_path / "MARKER-pickle-ran")


@pytest.fixture(autouse=True, scope="session")
def _run_key(tmp_path_factory):
    """The key that signs a run's checksums (scara_training.run_folder): a session's own, not the user's."""
    import os

    os.environ["SCARA_GYM_RUN_KEY"] = str(tmp_path_factory.mktemp("key") / "run-key")
    yield
