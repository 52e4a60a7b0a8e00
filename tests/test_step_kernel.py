"""The compiled step (scara_gym/_step.c) against the env's Python step, its oracle: same bits, same errors."""

import os
import pickle
import tracemalloc

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import baselines  # noqa: E402
from scara_gym import dynamics, step_kernel  # noqa: E402
from scara_gym.env import INFO_KEYS, ScaraTrackEnv  # noqa: E402
from scara_gym.kinematics import forward  # noqa: E402


class JointPD:
    """A stateless inner controller returning a list (not an array): stiff PD on the joint reference."""

    def reset(self, task):
        self.traj, self.params = task.trajectory, task.params

    def __call__(self, t, q, qd):
        q_d, qd_d, _ = self.traj.sample_joint(np.array([t]), self.params)
        return (np.array([400.0, 200.0, 4000.0, 10.0]) * (q_d[0] - q) + 20.0 * (qd_d[0] - qd)).tolist()


class ZeroTorque:
    """The smallest inner controller: τ = 0."""

    def reset(self, task):
        pass

    def __call__(self, t, q, qd):
        return np.zeros(4)


#: what the compiled step covers: everything but measurement noise and rendering (kwargs factories: an inner
#: controller is stateful, each env gets its own)
CASES = {
    "default": dict,
    "10ms": lambda: {"control_dt": 0.01},
    "randomised": lambda: {"trajectory": "random", "payload_range": (1.0, 5.0), "friction_range": (0.8, 1.2),
                           "init_noise": 1e-3, "window": 2.0, "payload_known": True},
    "tight": lambda: {"max_position_error": 0.002, "reward_weights": {"effort": 0.3}, "position_scale": 0.01},
    "inner-id-10ms": lambda: {"inner_controller": baselines.make("inverse_dynamics"), "control_dt": 0.01,
                              "residual_scale": (0.02, 0.02, 0.2, 0.02), "window": 1.0},
    "inner-adaptive-1ms": lambda: {"inner_controller": baselines.make("adaptive"), "window": 0.5},
    "inner-pd-list": lambda: {"inner_controller": JointPD(), "control_dt": 0.002, "residual_scale": 0.5,
                              "window": 0.5},
}


def _pair(monkeypatch, factory=dict, **kwargs):
    compiled = ScaraTrackEnv(**factory(), **kwargs)
    monkeypatch.setenv("SCARA_GYM_PYTHON_STEP", "1")
    python = ScaraTrackEnv(**factory(), **kwargs)
    monkeypatch.delenv("SCARA_GYM_PYTHON_STEP")
    assert compiled.compiled_step and not python.compiled_step
    return compiled, python


def _unaligned(a):
    out = np.ndarray((4,), np.float64, np.zeros(4 * 8 + 1, dtype=np.uint8), offset=1)
    out[:] = a
    assert not out.flags.aligned
    return out


def _actions(seed, n):
    """Mixed actions: small and out-of-range; float32, float64, big-endian, unaligned, strided, int and bool
    arrays; lists and tuples; ±1 exactly; finite entries whose sum overflows."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        a = rng.normal(0.0, 0.4 if k % 7 else 1.5, 4)
        kind = k % 11
        if kind == 0:
            yield a.astype(np.float32)
        elif kind == 1:
            yield a
        elif kind == 2:
            yield a.tolist()
        elif kind == 3:
            yield np.repeat(a, 2)[::2]  # non-contiguous
        elif kind == 4:
            yield np.array([1.0, -1.0, a[2], a[3]], dtype=np.float32)
        elif kind == 5:
            yield a.astype(">f4")
        elif kind == 6:
            yield _unaligned(a)
        elif kind == 7:
            yield tuple(a)
        elif kind == 8:
            yield np.array([0, 1, -2, 0]) if k % 3 else np.array([True, False, False, True])
        elif kind == 9:
            yield np.array([1e308, 1e308, -1e308, a[3]])
        else:
            yield a.astype(np.float32)


def _hold_actions(env, info, seed, n):
    """Quill gravity compensation plus small noise: keeps an episode alive for n steps."""
    g3 = -dynamics.gravity(np.zeros(4), env.params.with_payload(info["payload_mass"]))[2]
    hold = np.array([0.0, 0.0, -g3 / env.params.effort_limits[2], 0.0])
    rng = np.random.default_rng(seed)
    return [(hold + rng.normal(0.0, 0.002, 4)).astype(np.float32) for _ in range(n)]


def _assert_same_info(i1, i2):
    assert list(i1) == list(i2) == [k for k, _ in INFO_KEYS]
    for key in i1:
        v1, v2 = i1[key], i2[key]
        assert type(v1) is type(v2), key
        if isinstance(v1, np.ndarray):
            assert v1.dtype == v2.dtype and v1.shape == v2.shape and v1.tobytes() == v2.tobytes(), key
            assert not v1.flags.writeable and not v2.flags.writeable, key
        else:
            assert v1 == v2 or (v1 != v1 and v2 != v2), key


def _run_both(compiled, python, seed, n):
    episodes = 0
    o1, i1 = compiled.reset(seed=seed)
    o2, i2 = python.reset(seed=seed)
    for action in _actions(seed, n):
        assert o1.dtype == o2.dtype == np.float32 and o1.tobytes() == o2.tobytes()
        _assert_same_info(i1, i2)
        o1, r1, t1, u1, i1 = compiled.step(action)
        o2, r2, t2, u2, i2 = python.step(action)
        assert (r1, t1, u1) == (r2, t2, u2) and type(r1) is type(r2) is float
        if t1 or u1:
            episodes += 1
            seed += 1
            o1, i1 = compiled.reset(seed=seed)
            o2, i2 = python.reset(seed=seed)
    return episodes


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_is_bit_identical_to_the_python_step(monkeypatch, case):
    assert step_kernel.available()  # make test builds it: CI exercises the compiled step
    compiled, python = _pair(monkeypatch, CASES[case])
    episodes = _run_both(compiled, python, seed=11, n=1500 if "inner" not in case else 600)
    assert episodes >= 1  # the mixed actions end episodes: termination paths compared too


def test_info_matches_mujoco_and_the_kinematics_independently():
    env = ScaraTrackEnv()
    env.reset(seed=0)
    for action in _actions(2, 50):
        _, _, term, _, info = env.step(action)
        assert not term
    np.testing.assert_array_equal(info["q"], env.data.qpos)
    np.testing.assert_array_equal(info["qd"], env.data.qvel)
    np.testing.assert_array_equal(info["tau"], env.data.ctrl)
    np.testing.assert_allclose(info["x"], forward(env.data.qpos, env.params), atol=1e-12)
    assert info["t"] == pytest.approx(env.data.time, abs=1e-12)


def test_divergence_and_errors_match(monkeypatch):
    compiled, python = _pair(monkeypatch)
    for env in (compiled, python):
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(np.zeros(4))
        env.reset(seed=0)
        env.data.qfrc_applied[:] = 1e40
    s1, s2 = compiled.step(np.zeros(4)), python.step(np.zeros(4))
    assert s1[2] and s1[4]["diverged"] and s1[4]["termination"] == "diverged"
    assert s1[0].tobytes() == s2[0].tobytes() and s1[1:4] == s2[1:4]
    _assert_same_info(s1[4], s2[4])
    for bad, match in [(np.array([np.nan, 0, 0, 0]), "finite"), (np.zeros(3), "shape"), ("abcd", "shape"),
                       ([0.0, np.inf, 0.0, 0.0], "finite"), (np.zeros((2, 2)), "shape")]:
        for env in (compiled, python):
            env.data.qfrc_applied[:] = 0.0
            env.reset(seed=0)
            with pytest.raises(ValueError, match=match):
                env.step(bad)
    for env in (compiled, python):  # still usable after a bad action: run to the end, then one step too many
        term = trunc = False
        while not (term or trunc):
            _, _, term, trunc, info = env.step(np.zeros(4))  # the quill falls: position error
        assert info["termination"] == "position_error"
        with pytest.raises(RuntimeError, match="episode is over"):
            env.step(np.zeros(4))


def test_kernel_state_is_validated():
    env = ScaraTrackEnv()
    env.reset(seed=0)
    state = env._kernel.get_state()
    n = len(env._ref_table) - 1
    for bad in [(n + 1, n + 1, *state[2:]), (-1, *state[1:]), (3, 2, *state[2:]), state[:5], [*state]]:
        with pytest.raises((ValueError, TypeError)):
            env._kernel.set_state(tuple(bad) if not isinstance(bad, list) else bad)
    env._kernel.set_state(state)
    env.step(np.zeros(4))


@pytest.mark.parametrize("python_after", [False, True])
def test_pickle_mid_episode_continues_bit_identically(monkeypatch, python_after):
    """A compiled-step env pickled mid-episode continues the same, also where only the Python step runs."""
    env = ScaraTrackEnv(payload_range=(1.0, 5.0))
    _, info = env.reset(seed=4)
    actions = _hold_actions(env, info, 4, 600)
    for a in actions[:300]:
        env.step(a)
    blob = pickle.dumps(env)
    if python_after:
        monkeypatch.setenv("SCARA_GYM_PYTHON_STEP", "1")
    clone = pickle.loads(blob)
    assert clone.compiled_step != python_after
    for a in actions[300:]:
        s1, s2 = env.step(a), clone.step(a)
        assert s1[0].tobytes() == s2[0].tobytes() and s1[1:4] == s2[1:4]
        _assert_same_info(s1[4], s2[4])
        assert not (s1[2] or s1[3])


def test_python_step_env_unpickled_where_the_compiled_step_runs(monkeypatch):
    monkeypatch.setenv("SCARA_GYM_PYTHON_STEP", "1")
    env = ScaraTrackEnv()
    _, info = env.reset(seed=1)
    actions = _hold_actions(env, info, 1, 500)
    for a in actions[:200]:
        env.step(a)
    blob = pickle.dumps(env)
    monkeypatch.delenv("SCARA_GYM_PYTHON_STEP")
    clone = pickle.loads(blob)
    assert not env.compiled_step and clone.compiled_step
    for a in actions[200:]:
        s1, s2 = env.step(a), clone.step(a)
        assert s1[0].tobytes() == s2[0].tobytes() and s1[1:4] == s2[1:4]
        _assert_same_info(s1[4], s2[4])
        assert not (s1[2] or s1[3])


def test_compiled_step_does_not_leak():
    env = ScaraTrackEnv()
    action = np.zeros(4, dtype=np.float32)

    def run(n):
        env.reset(seed=0)
        for _ in range(n):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset(seed=0)

    run(2000)
    tracemalloc.start()
    run(1000)
    before = tracemalloc.get_traced_memory()[0]
    run(20000)
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert grown < 200_000  # one leaked info per step would be tens of MB


def test_uses_of_the_python_step():
    assert ScaraTrackEnv().compiled_step
    assert ScaraTrackEnv(inner_controller=ZeroTorque()).compiled_step
    for kwargs in ({"position_noise": 1e-5}, {"velocity_noise": 1e-4}, {"render_mode": "rgb_array"}):
        assert not ScaraTrackEnv(**kwargs).compiled_step, kwargs


def test_inner_controller_errors_propagate_the_same(monkeypatch):
    class Failing:
        def __init__(self):
            self.calls = 0

        def reset(self, task):
            pass

        def __call__(self, t, q, qd):
            self.calls += 1
            if self.calls == 3:
                raise ArithmeticError("controller failed")
            return [0.0, 0.0, 0.0] if self.calls == 2 else np.zeros(4)

    compiled, python = _pair(monkeypatch, lambda: {"inner_controller": Failing(), "control_dt": 0.005})
    for env in (compiled, python):
        env.reset(seed=0)
        with pytest.raises(IndexError):  # the second call returns 3 entries
            env.step(np.zeros(4))
        with pytest.raises(ArithmeticError, match="controller failed"):
            env.step(np.zeros(4))
        env.inner_controller.calls = 10
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.zeros(4))  # usable again
        assert info["t"] == pytest.approx(0.005)


def test_a_replaced_inner_controller_takes_effect_at_the_next_reset(monkeypatch):
    compiled, python = _pair(monkeypatch, lambda: {"control_dt": 0.01, "window": 0.5})
    for env in (compiled, python):
        env.reset(seed=0)
        env.step(np.zeros(4))
        env.inner_controller = JointPD()
    _run_both(compiled, python, seed=3, n=120)
    assert compiled._kernel_for[0] is compiled.inner_controller


def test_a_deep_copy_steps_its_own_mjdata():
    """The kernel holds addresses: a copied env must get a kernel on the copy's buffers, not the original's."""
    import copy

    env = ScaraTrackEnv()
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(4))
    clone = copy.deepcopy(env)
    q = env.data.qpos.copy()
    for _ in range(100):
        clone.step(np.zeros(4))
    np.testing.assert_array_equal(env.data.qpos, q)
    assert not np.array_equal(clone.data.qpos, q)
    assert clone._kernel.get_state() != env._kernel.get_state()
    twin = copy.deepcopy(env)
    s1, s2 = env.step(np.zeros(4)), twin.step(np.zeros(4))  # and a copy continues the same
    assert s1[0].tobytes() == s2[0].tobytes() and s1[1:4] == s2[1:4]


def test_an_env_held_by_its_own_inner_controller_is_collected():
    import gc
    import weakref

    ctrl = ZeroTorque()
    env = ScaraTrackEnv(inner_controller=ctrl)
    ctrl.env = env  # a cycle through the compiled step: env -> kernel -> controller -> env
    env.reset(seed=0)
    env.step(np.zeros(4))
    gone = weakref.ref(env)
    del env, ctrl
    gc.collect()
    assert gone() is None
