"""The compiled form (scara_gym.compiled): it rounds as Python floats do, it is cached on disk, and a process that
would compile says so."""

import math
from fractions import Fraction

import numpy as np
import pytest

from scara_gym import compiled, dynamics, kinematics
from scara_gym.params import ScaraParams
from scara_gym.tracking import wrap


def test_kernels_round_every_operation_as_python_floats_do():
    """k(q) and τ of the compiled scalar functions against the same expressions evaluated by CPython on floats (no
    fused multiply-add, no reassociation): equal to the bit."""
    p = ScaraParams().with_payload(2.0)
    k = dynamics.constants(p)
    rng = np.random.default_rng(3)
    for q, qd, qdd in rng.uniform(-2.0, 2.0, (200, 3, 4)).tolist():
        t1, t2, d3, t4 = q
        t12 = t1 + t2
        assert kinematics.pose_of(t1, t2, d3, t4, p.a1, p.a2, p.d0) == (
            p.a1 * math.cos(t1) + p.a2 * math.cos(t12), p.a1 * math.sin(t1) + p.a2 * math.sin(t12), p.d0 - d3,
            t12 - t4)
        c2, h = math.cos(t2), k[1] * math.sin(t2)
        b12 = k[2] + k[1] * c2
        tau1 = (k[0] + 2.0 * k[1] * c2 + k[6]) * qdd[0] + b12 * qdd[1] - k[3] * qdd[3] \
            - h * (2.0 * qd[0] + qd[1]) * qd[1] + k[10] * qd[0]
        assert dynamics.inverse_dynamics_of(t2, tuple(qd), tuple(qdd), k)[0] == tau1



def test_fma_rounds_a_product_and_a_sum_once():
    """compiled.fma(a, b, c) is a·b + c exact, then rounded (what numpy's BLAS does on x86-64 with FMA)."""
    rng = np.random.default_rng(5)
    fused = 0
    for a, b, c in rng.normal(size=(2000, 3)).tolist():
        exact = float(Fraction(a) * Fraction(b) + Fraction(c))
        assert compiled.fma(a, b, c) == exact
        fused += exact != a * b + c
    assert fused > 100  # it is not the two roundings of a * b + c
    assert compiled.fma(1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30, -1.0) == -(2.0 ** -60)  # a * b + c gives 0.0

def test_the_angle_wrapping_is_pythons_modulo_on_floats_and_arrays():
    x = np.concatenate([np.random.default_rng(0).uniform(-40.0, 40.0, 5000), [math.pi, -math.pi, 0.0, -0.0]])
    want = [(v + math.pi) % (2.0 * math.pi) - math.pi for v in x.tolist()]
    assert wrap(x).tolist() == want
    assert [float(wrap(v)) for v in x[:50].tolist()] == want[:50]
    assert all(-math.pi <= v < math.pi for v in want)


def test_a_process_without_the_cache_says_that_it_compiles(tmp_path, monkeypatch, capsys):
    for name in ("scara_gym", "scara_baselines"):
        (tmp_path / name / "__pycache__").mkdir(parents=True)
    monkeypatch.setattr(compiled, "_PACKAGE_ROOT", tmp_path)
    monkeypatch.setattr(compiled, "_announced", False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    compiled.announce()
    assert "compiling the simulation kernels" in capsys.readouterr().err
    compiled.announce()  # once per process
    assert capsys.readouterr().err == ""
    for name in ("scara_gym", "scara_baselines"):
        (tmp_path / name / "__pycache__" / "tracking._observe-1.py311.nbi").write_bytes(b"")
    monkeypatch.setattr(compiled, "_announced", False)
    compiled.announce()
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("package", ["scara_gym", "scara_baselines"])
def test_called_kernels_are_cached_beside_their_source(package):
    """numba wrote the kernels this process ran into the package's __pycache__ (what announce() looks for)."""
    import gymnasium as gym

    import scara_baselines

    env = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("pd_gravity"))
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    assert compiled.cached(compiled._PACKAGE_ROOT / package)


def test_an_edit_to_any_kernel_source_retires_every_cached_kernel_of_the_packages(tmp_path):
    """numba checks a cached kernel against its own file only; refresh() keeps one digest of all the kernels'
    sources: an edit of kinematics.py retires tracking's cached kernels too, and nothing else of __pycache__."""
    for name in ("scara_gym", "scara_baselines"):
        (tmp_path / name / "__pycache__").mkdir(parents=True)
        for src in (compiled._PACKAGE_ROOT / name).glob("*.py"):
            (tmp_path / name / src.name).write_bytes(src.read_bytes())
    cache = tmp_path / "scara_gym" / "__pycache__"
    kernel, other = cache / "tracking._observe-287.py311.nbi", cache / "tracking.cpython-311.pyc"
    for path in (kernel, other, cache / "notours.f-1.py311.nbi"):
        path.write_bytes(b"x")
    compiled.refresh(tmp_path)  # no digest yet: the cache may be of any source
    assert not kernel.exists() and other.exists() and (cache / "notours.f-1.py311.nbi").exists()
    kernel.write_bytes(b"x")
    compiled.refresh(tmp_path)  # the same sources: kept
    assert kernel.exists()
    (tmp_path / "scara_gym" / "kinematics.py").write_text((tmp_path / "scara_gym" / "kinematics.py").read_text()
                                                          + "\n# an edit\n")
    compiled.refresh(tmp_path)
    assert not kernel.exists() and other.exists()
    assert (cache / "scara-kernels.digest").read_text() == compiled.sources_digest(tmp_path)


def test_mj_step_from_a_kernel_is_the_bindings_mj_step():
    """A kernel stepping through mj_step's C address gives the state the Python binding's mj_step gives, to the
    bit (the same C function, the same model and data), with a warning counter reached the same way."""
    import mujoco
    from numba import njit

    from scara_gym import mjcf
    from scara_gym.native_step import addresses, mj_step

    @njit
    def steps(function, model, data, n):
        for _ in range(n):
            mj_step(function, model, data)

    model = mjcf.load_model(ScaraParams())
    ours, theirs = mujoco.MjData(model), mujoco.MjData(model)
    for d in (ours, theirs):
        d.ctrl[:] = (40.0, -20.0, 150.0, 3.0)
    mujoco.mj_step(model, theirs, 700)
    steps(*addresses(model, ours), 700)
    assert ours.time == theirs.time == pytest.approx(0.7)
    np.testing.assert_array_equal(ours.qpos, theirs.qpos)
    np.testing.assert_array_equal(ours.qvel, theirs.qvel)
    assert not np.array_equal(ours.qpos, model.qpos0)  # it moved
    for d in (ours, theirs):
        d.qvel[0] = np.nan  # MuJoCo resets the state and counts a warning
    mujoco.mj_step(model, theirs)
    steps(*addresses(model, ours), 1)
    bad = int(mujoco.mjtWarning.mjWARN_BADQVEL)
    assert ours.warning[bad].number == theirs.warning[bad].number == 1
