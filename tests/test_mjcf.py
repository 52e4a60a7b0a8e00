"""The MJCF: the model built from ScaraParams is, to the last bit, the model the f-string generator of c631572 built."""

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from scara_gym.mjcf import HOME_KEY, TOOL_SITE, home_qpos, load_model, robot_spec, scene_spec, to_xml
from scara_gym.params import ScaraParams

#: The f-string generator's XML (scara_gym/mjcf.py ``to_xml`` at c631572), one file per case: an independent oracle.
OLD_XML = Path(__file__).parent / "data" / "mjcf_c631572"

#: case name -> (params, integrator) whose old XML is OLD_XML/<name>.xml.
CASES: dict[str, tuple[ScaraParams, str]] = {
    "default": (ScaraParams(), "implicitfast"),
    "payload_0kg": (ScaraParams().with_payload(0.0), "implicitfast"),
    "payload_5kg": (ScaraParams().with_payload(5.0), "implicitfast"),
    "rk4": (ScaraParams(), "RK4"),
    "euler_changed_robot": (ScaraParams().replace(
        a1=0.45, a2=0.55, l1=0.2, l2=0.3, d0=1.2, link1_mass=11.0, link2_mass=6.5, quill_mass=2.5, wrist_mass=0.8,
        link1_inertia=(0.012, 0.25, 0.26), wrist_inertia=(2e-3, 2e-3, 3e-3), payload_mass=1.5,
        payload_inertia=(1e-3, 2e-3, 2.5e-3), gear_ratios=(60.0, 40.0, 2.0 * math.pi / 0.01, 25.0),
        rotor_inertias=(3e-4, 1.5e-4, 1e-4, 3e-5), motor_viscous=(2e-3, 1e-3, 2e-4, 6e-4),
        joint_lower=(-2.5, -2.6, 0.2, -6.0), joint_upper=(2.4, 2.7, 1.1, 5.5),
        effort_limits=(200.0, 90.0, 350.0, 8.0), gravity=9.80665), "Euler"),
}

#: What a keyframe adds to a model: its arrays, its name (in the names buffer and the name hash map) and the sizes.
KEYFRAME_FIELDS = {"nkey", "name_keyadr", "names", "names_map", "nnames", "nnames_map", "nbuffer", "signature"}


def _num(x: float) -> str:
    """``x`` as MuJoCo's XML writer prints it: the shortest text that reads back to the same double."""
    return f"{x:g}" if float(f"{x:g}") == x else repr(x)


def todays_scene(xml: str, params: ScaraParams) -> str:
    """A frozen model's text with the scene of today (issue 29, the ``top`` camera's frame no longer washed out):
    a dimmed headlight, a matte floor 2.5 reaches wide, the ``top`` camera straight down on the base from
    d0 + 2.6 reaches. Rendering only: nothing of the robot or its physics is touched."""
    reach = params.a1 + params.a2
    out = xml.replace('    <quality shadowsize="2048"/>\n', '    <quality shadowsize="2048"/>\n'
                      '    <headlight diffuse="0.3 0.3 0.3" specular="0.3 0.3 0.3"/>\n')
    out = out.replace('texrepeat="8 8" reflectance="0.05"', 'texrepeat="10 10" specular="0" shininess="0" '
                      'reflectance="0.05"')
    out = re.sub(r'(<geom name="floor"[^>]*?size=")[^"]*"', rf'\g<1>{_num(2.5 * reach)} {_num(2.5 * reach)} 0.05"', out)
    out = re.sub(r'(<camera name="top"[^>]*?pos=")[^"]*"', rf'\g<1>0 0 {_num(params.d0 + 2.6 * reach)}"', out)
    assert out.count("<headlight") == 1 and out.count('texrepeat="10 10"') == 1, "the frozen scene is not the old one"
    return out


def old_model(case: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(todays_scene((OLD_XML / f"{case}.xml").read_text(), CASES[case][0]))


def model_fields(obj, prefix: str = "", depth: int = 0) -> dict:
    """Every array and number of an MjModel, with its option, visual and statistic structs (``opt.timestep``)."""
    out = {}
    for name in dir(obj):
        value = getattr(obj, name) if not name.startswith("_") else None
        if value is None or callable(value):
            continue
        if isinstance(value, np.ndarray | int | float | bytes | str):
            out[prefix + name] = value
        elif depth < 2 and type(value).__module__.startswith("mujoco"):
            out.update(model_fields(value, f"{prefix}{name}.", depth + 1))
    return out


def differing_fields(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """Names of the fields whose values are not bit-identical (arrays: same dtype, shape and bytes)."""
    fa, fb = model_fields(a), model_fields(b)
    assert fa.keys() == fb.keys()
    return sorted(k for k, va in fa.items() if not _same(va, fb[k]))


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return type(a) is type(b) and a == b


def test_the_field_walk_covers_the_whole_model():
    fields = model_fields(load_model())
    assert len(fields) > 600
    assert {"body_mass", "dof_armature", "geom_matid", "mat_rgba", "tex_data", "names", "opt.timestep",
            "opt.integrator", "vis.global_.offwidth", "stat.meaninertia", "nq"} <= fields.keys()


@pytest.mark.parametrize("case", sorted(CASES))
def test_model_equals_the_f_string_models_bit_for_bit_but_for_the_keyframe(case):
    params, integrator = CASES[case]
    new, old = load_model(params, integrator), old_model(case)
    extra = [k for k in differing_fields(old, new) if k not in KEYFRAME_FIELDS and not k.startswith("key_")]
    assert not extra
    assert old.nkey == 0 and new.names[:old.nnames] == old.names  # every name as before, the keyframe's after them


@pytest.mark.parametrize("case", sorted(CASES))
def test_both_models_step_to_the_same_states_bit_for_bit(case):
    params, integrator = CASES[case]
    models = load_model(params, integrator), old_model(case)
    datas = [mujoco.MjData(m) for m in models]
    for d in datas:
        d.qpos[:] = params.lower + 0.3 * (params.upper - params.lower)
    phase = np.arange(4)
    for k in range(400):
        for m, d in zip(models, datas, strict=True):
            d.ctrl[:] = 0.3 * params.effort * np.sin(2 * math.pi * k / 100 + phase)
            mujoco.mj_step(m, d)
        new, old = datas
        for name in ("qpos", "qvel", "qacc", "qfrc_actuator", "site_xpos"):
            assert getattr(new, name).tobytes() == getattr(old, name).tobytes(), (k, name)


@pytest.mark.parametrize("case", sorted(CASES))
def test_without_its_keyframe_the_spec_is_the_f_string_model_in_every_field(case):
    params, integrator = CASES[case]
    spec = scene_spec(params, integrator)
    spec.delete(spec.key(HOME_KEY))
    assert differing_fields(old_model(case), spec.compile()) == []


@pytest.mark.parametrize("case", sorted(CASES))
def test_home_keyframe_resets_to_the_stated_pose_inside_the_joint_ranges(case):
    params, integrator = CASES[case]
    model = load_model(params, integrator)
    data = mujoco.MjData(model)
    data.qpos[:] = 0.1
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEY).id)
    mujoco.mj_forward(model, data)
    assert data.qpos.tobytes() == home_qpos(params).tobytes()
    assert np.all(params.lower < data.qpos) and np.all(data.qpos < params.upper)
    assert not data.efc_J.size, "no joint limit is active at home"
    assert not data.qvel.any() and not data.ctrl.any()


def test_home_is_mid_range_with_the_elbow_at_a_right_angle_on_the_reports_branch():
    p = ScaraParams()
    np.testing.assert_array_equal(home_qpos(p), [0.0, -math.pi / 2, 0.65, 0.0])
    narrow = p.replace(joint_lower=(-1.0, 0.2, 0.3, -1.0), joint_upper=(1.0, 2.0, 1.0, 1.0))
    np.testing.assert_array_equal(home_qpos(narrow), [0.0, 1.1, 0.65, 0.0])  # -pi/2 outside θ2's range: its middle


@pytest.mark.parametrize("case", sorted(CASES))
def test_to_xml_compiles_to_the_same_model_bit_for_bit(case):
    params, integrator = CASES[case]
    from_text = mujoco.MjModel.from_xml_string(to_xml(params, integrator))
    assert differing_fields(load_model(params, integrator), from_text) == []


def test_robot_spec_is_the_robot_without_the_scene():
    robot, scene = robot_spec().compile(), load_model()
    assert (robot.ncam, robot.nlight, robot.ntex) == (0, 0, 0) and robot.ngeom == scene.ngeom - 1  # no floor
    assert robot.site(TOOL_SITE).id == 0 and robot.nu == 4 and robot.nkey == 1
    for name in ("body_mass", "body_inertia", "body_pos", "body_ipos", "jnt_range", "dof_armature", "dof_damping",
                 "actuator_ctrlrange", "key_qpos", "opt.timestep", "opt.integrator", "opt.gravity"):
        a, b = (model_fields(m)[name] for m in (robot, scene))
        assert _same(a, b), name


def test_unknown_integrator_is_rejected_by_name():
    with pytest.raises(ValueError, match="integrator.*implicitfast"):
        load_model(ScaraParams(), "leapfrog")
