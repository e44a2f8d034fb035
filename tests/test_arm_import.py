"""A user's arm (URDF or MJCF) read into a checked free-floating MuJoCo model (verification.arm).

The end-effector position is checked against this file's own forward kinematics of the URDF
origins and axes (not MuJoCo's, not the module's); the masses against the URDF's own numbers.
"""

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from verification.arm import SUPPORTED_N, ArmError, draw_arm, load_arm, read_arm
from verification.arm.urdf import parse_urdf, plan_chain, urdf_spec
from verification.errors import EXIT_INPUT, exit_code

ARMS = Path(__file__).resolve().parent / "data" / "arms"
ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "plant" / "models" / "ssrms7.xml"
CASES = [("arm3.urdf", 3, "base_link"), ("srms6.urdf", 6, "orbiter"), ("arm10.urdf", 10, "base_link")]


# ------------------------------------------------------------------ independent URDF kinematics
def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis, q):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(q) * kx + (1 - math.cos(q)) * kx @ kx


def urdf_fk(path, leaf, angles):
    """World position of link ``leaf``'s origin, the root at the origin, hinge angles by name."""
    root = ET.parse(path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain = []
    link = leaf
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].find("parent").get("link")
    R, p = np.eye(3), np.zeros(3)
    for j in reversed(chain):
        o = j.find("origin")
        xyz = np.array([float(v) for v in o.get("xyz").split()])
        rpy = [float(v) for v in o.get("rpy").split()]
        p = p + R @ xyz
        R = R @ _rpy(*rpy)
        if j.get("type") in ("revolute", "continuous"):
            R = R @ _axis_angle([float(v) for v in j.find("axis").get("xyz").split()], angles[j.get("name")])
    return p


def urdf_masses(path):
    return {
        lk.get("name"): float(lk.find("inertial/mass").get("value"))
        for lk in ET.parse(path).getroot().findall("link")
        if lk.find("inertial") is not None
    }


def _kinematics(model, q):
    d = mujoco.MjData(model)
    d.qpos[3] = 1.0
    d.qpos[7:] = q
    mujoco.mj_kinematics(model, d)
    return d


# ------------------------------------------------------------------ the three test arms
@pytest.mark.parametrize("name,n,base", CASES)
def test_urdf_arm_is_a_free_base_with_n_hinges(name, n, base):
    arm = load_arm(ARMS / name)
    m = mujoco.MjModel.from_xml_string(arm.mjcf)
    assert arm.kind == "urdf" and arm.n == n and m.njnt == n + 1 and m.nbody == n + 2
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and m.jnt_bodyid[0] == 1 and m.body(1).name == base
    assert all(t == mujoco.mjtJoint.mjJNT_HINGE for t in m.jnt_type[1:])
    assert m.site("eef").id >= 0 and m.site_bodyid[m.site("eef").id] == m.nbody - 1


@pytest.mark.parametrize("name,n,base", CASES)
def test_end_effector_site_is_tool0_by_the_urdf_kinematics(name, n, base):
    arm = load_arm(ARMS / name)
    joints = [j.name for j in arm.table.joints]
    rng = np.random.default_rng(7)
    for q in (np.zeros(n), rng.uniform(-2.0, 2.0, n)):
        d = _kinematics(arm.model, q)
        expected = urdf_fk(ARMS / name, "tool0", dict(zip(joints, q)))
        np.testing.assert_allclose(d.site_xpos[arm.model.site("eef").id], expected, rtol=0, atol=1e-12)
        assert np.linalg.norm(expected) > 0.5  # a real offset, not a trivial zero


@pytest.mark.parametrize("name,n,base", CASES)
def test_base_mass_and_total_mass_are_the_urdf_s(name, n, base):
    arm = load_arm(ARMS / name)
    masses = urdf_masses(ARMS / name)
    assert arm.model.body_mass[1] == masses[base]
    assert math.isclose(float(np.sum(arm.model.body_mass)), sum(masses.values()), rel_tol=1e-12)
    assert math.isclose(arm.table.total_mass, sum(masses.values()), rel_tol=1e-12)


def test_mujoco_alone_drops_the_root_mass_and_the_tool0_link():
    """What the import works around (MuJoCo 4.1 reading the URDF directly)."""
    raw = mujoco.MjModel.from_xml_path(str(ARMS / "arm3.urdf"))
    assert raw.nbody == 4 and raw.njnt == 3  # no free joint; base_link fused into the world
    assert math.isclose(float(np.sum(raw.body_mass)), 6.0) and raw.body_mass[0] == 0.0
    assert mujoco.mj_name2id(raw, mujoco.mjtObj.mjOBJ_BODY, "tool0") == -1


def test_fixed_flange_is_fused_into_the_wrist_roll_link():
    arm = load_arm(ARMS / "srms6.urdf")
    assert [b.name for b in arm.table.bodies][-1] == "wrist_roll_link"
    assert arm.table.bodies[-1].mass == 60.0  # 40 kg link + 20 kg flange


def test_written_mjcf_is_the_compiled_model_to_the_last_digits():
    robot, root_el, problems = parse_urdf(ARMS / "srms6.urdf")
    plan, more, _ = plan_chain(robot, "srms6.urdf")
    assert not problems and not more
    direct = urdf_spec(root_el, plan).compile()
    written = load_arm(ARMS / "srms6.urdf").model
    for field in (
        "body_pos",
        "body_quat",
        "body_ipos",
        "body_iquat",
        "body_mass",
        "body_inertia",
        "jnt_axis",
        "site_pos",
    ):
        np.testing.assert_allclose(
            getattr(written, field), getattr(direct, field), rtol=1e-15, atol=1e-15, err_msg=field
        )


def test_plant_and_controller_load_the_written_arm(tmp_path):
    from controller_fmu.nominal import NominalModel
    from plant.mjcf import describe_model

    arm = load_arm(ARMS / "srms6.urdf")
    out = arm.write_mjcf(tmp_path / "srms6.xml")
    info = describe_model(str(out))
    assert info.n_joints == 6 and info.joint_names == tuple(j.name for j in arm.table.joints)
    nom = NominalModel(out)
    assert nom.n == 6 and nom.nv == 12 and nom.site_id("eef") >= 0
    M = nom.mass_matrix(np.zeros(6))
    assert math.isclose(M[0, 0], arm.table.total_mass, rel_tol=1e-12)


def test_ratings_and_limits_come_from_the_urdf_limit():
    t = load_arm(ARMS / "srms6.urdf").table
    rows = {j.name: j for j in t.joints}
    assert (rows["shoulder_yaw"].effort, rows["elbow_pitch"].effort, rows["wrist_roll"].effort) == (1300, 1100, 650)
    assert rows["wrist_roll"].velocity == 0.0785 and rows["wrist_roll"].lower is None
    assert rows["elbow_pitch"].lower == pytest.approx(math.radians(-160), abs=1e-15)
    assert rows["elbow_pitch"].upper == pytest.approx(math.radians(2.4), abs=1e-15)
    assert rows["elbow_pitch"].parent == "upper_arm" and rows["elbow_pitch"].child == "lower_arm"
    data = json.loads(json.dumps(t.as_dict()))
    assert data["n"] == 6 and len(data["bodies"]) == 7
    md = t.to_markdown()
    assert "| 3 | elbow_pitch | upper_arm | lower_arm | (0 0 1) | -160.0 | 2.4 | 1100 |" in md


def test_body_inertia_tensor_is_the_urdf_s():
    """A link with products of inertia keeps its full tensor (body frame = its link frame)."""
    row = {b.name: b for b in load_arm(ARMS / "srms6.urdf").table.bodies}["wrist_yaw_link"]
    want = np.array([[0.9, 0.01, -0.02], [0.01, 0.95, 0.015], [-0.02, 0.015, 0.5]])
    np.testing.assert_allclose(np.array(row.inertia), want, rtol=0, atol=1e-12)


def test_drawing_is_a_png_at_the_home_pose(tmp_path):
    arm = load_arm(ARMS / "srms6.urdf")
    out = draw_arm(arm.model, tmp_path / "arm.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


# ------------------------------------------------------------------ the bundled arm
def test_bundled_ssrms_passes_with_its_seven_joints_and_masses():
    arm = load_arm(BUNDLED)
    assert arm.kind == "mjcf" and arm.n == 7 and not arm.warnings
    assert [b.mass for b in arm.table.bodies] == [1000.0, 42.5, 42.5, 70.0, 70.0, 42.5, 42.5, 42.5]
    assert arm.table.total_mass == 1352.5
    orig = mujoco.MjModel.from_xml_path(str(BUNDLED))
    q = np.radians([0, 30, 30, -60, 30, 30, 0])
    np.testing.assert_allclose(
        _kinematics(arm.model, q).site_xpos[0], _kinematics(orig, q).site_xpos[0], rtol=0, atol=1e-12
    )
    M = [np.zeros((13, 13)), np.zeros((13, 13))]
    for mm, out in zip((arm.model, orig), M):
        d = _kinematics(mm, q)
        mujoco.mj_forward(mm, d)
        mujoco.mj_fullM(mm, d, out)
    np.testing.assert_allclose(M[0], M[1], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ rejections and warnings
def _variant(tmp_path, old, new, src="arm3.urdf"):
    text = (ARMS / src).read_text()
    assert old in text, old
    out = tmp_path / "variant.urdf"
    out.write_text(text.replace(old, new, 1))
    return out


def _problems(path, **kw):
    arm = read_arm(path, **kw)
    assert not arm.ok and arm.model is None
    with pytest.raises(ArmError) as err:
        load_arm(path, **kw)
    assert list(err.value.problems) == list(arm.problems) and exit_code(err.value) == EXIT_INPUT
    for p in arm.problems:
        assert p.startswith(str(path)) and p.endswith(".") and "\n" not in p
    return arm.problems


J2 = '<joint name="joint2" type="revolute">'


@pytest.mark.parametrize("kind", ["prismatic", "planar"])
def test_prismatic_and_planar_are_rejected_by_name(tmp_path, kind):
    (p,) = _problems(_variant(tmp_path, J2, f'<joint name="joint2" type="{kind}">'))
    assert f"joint 'joint2' is {kind}" in p and "revolute and continuous" in p


def test_floating_below_the_root_is_rejected(tmp_path):
    (p,) = _problems(_variant(tmp_path, J2, '<joint name="joint2" type="floating">'))
    assert "joint 'joint2' is floating below the root" in p


def test_mimic_is_rejected(tmp_path):
    old = '<joint name="joint3" type="revolute">'
    (p,) = _problems(_variant(tmp_path, old, old + '<mimic joint="joint2" multiplier="1"/>'))
    assert "joint 'joint3' has <mimic>" in p


def test_a_hinge_off_the_chain_is_rejected(tmp_path):
    finger = (
        '<link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4"/></inertial></link>'
        '<joint name="finger_joint" type="revolute"><parent link="link2"/><child link="finger"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    (p,) = _problems(_variant(tmp_path, "</robot>", finger))
    assert "joint 'finger_joint'" in p and "off the chain from 'base_link' to 'tool0'" in p


def test_a_closed_chain_is_rejected(tmp_path):
    loop = '<joint name="loop" type="revolute"><parent link="link3"/><child link="link1"/></joint></robot>'
    (p,) = _problems(_variant(tmp_path, "</robot>", loop))
    assert "link 'link1' is the child of joints 'joint1' and 'loop'" in p and "closed chain" in p


def test_a_non_physical_inertia_is_rejected(tmp_path):
    bad = 'ixx="0.04246666666666667" ixy="0.0" ixz="0.0" iyy="0.04246666666666667" iyz="0.0" izz="0.5"'
    (p,) = _problems(
        _variant(
            tmp_path,
            'ixx="0.04246666666666667" ixy="0.0" ixz="0.0" iyy="0.04246666666666667" iyz="0.0" izz="0.0016"',
            bad,
        )
    )
    assert "link 'link1' has a non-physical inertia" in p and "sum of the other two" in p


def test_a_massless_moving_link_is_rejected(tmp_path):
    (p,) = _problems(_variant(tmp_path, '<mass value="2.0"/>', '<mass value="0.0"/>'))
    assert "link 'link1'" in p


def test_urdf_dynamics_is_rejected_pointing_at_the_plant_friction(tmp_path):
    old = '<limit lower="-3.0" upper="3.0" effort="20.0" velocity="1.0"/>'
    (p,) = _problems(_variant(tmp_path, old, old + '<dynamics damping="0.2" friction="0.0"/>'))
    assert "joint 'joint2' has <dynamics" in p and "friction_viscous" in p
    zero = _variant(tmp_path, old, old + '<dynamics damping="0" friction="0"/>')
    assert read_arm(zero).ok


def test_missing_and_package_meshes_warn_and_the_physics_stands(tmp_path):
    meshes = (
        '<link name="link1"><visual><geometry><mesh filename="meshes/missing.stl"/></geometry></visual>'
        '<collision><geometry><mesh filename="package://arm/meshes/link1.dae"/></geometry></collision>'
    )
    path = _variant(tmp_path, '<link name="link1">', meshes)
    with pytest.raises(ValueError):  # MuJoCo alone cannot compile it
        mujoco.MjModel.from_xml_path(str(path))
    arm = load_arm(path)
    assert arm.n == 3 and len(arm.warnings) == 2
    assert "mesh 'meshes/missing.stl'" in arm.warnings[0] and "package://arm/meshes/link1.dae" in arm.warnings[1]
    assert arm.model.body_mass.tolist() == load_arm(ARMS / "arm3.urdf").model.body_mass.tolist()


def test_n_outside_the_supported_range_is_a_problem(tmp_path):
    (p,) = _problems(_variant(tmp_path, '<joint name="joint3" type="revolute">', '<joint name="joint3" type="fixed">'))
    assert "2 hinge joints" in p and f"{SUPPORTED_N.start} to {SUPPORTED_N.stop - 1} are supported" in p


def test_every_problem_is_reported_at_once(tmp_path):
    text = (ARMS / "arm3.urdf").read_text()
    text = text.replace(J2, '<joint name="joint2" type="prismatic">')
    text = text.replace(
        '<joint name="joint3" type="revolute">', '<joint name="joint3" type="revolute"><mimic joint="joint1"/>'
    )
    text = text.replace('<mass value="50.0"/>', '<mass value="-50.0"/>')
    path = tmp_path / "many.urdf"
    path.write_text(text)
    probs = _problems(path)
    assert len(probs) >= 3
    assert any("joint2" in p for p in probs) and any("joint3" in p for p in probs)
    assert any("base_link" in p and "negative" in p for p in probs)


def test_end_effector_not_in_the_tree(tmp_path):
    (p,) = _problems(ARMS / "arm3.urdf", end_effector="gripper")
    assert "end effector 'gripper' is not a link" in p


def test_named_end_effector_moves_the_site():
    arm = load_arm(ARMS / "arm3.urdf", end_effector="link3")
    d = _kinematics(arm.model, np.zeros(3))
    np.testing.assert_allclose(
        d.site_xpos[0],
        urdf_fk(ARMS / "arm3.urdf", "link3", dict.fromkeys(("joint1", "joint2", "joint3"), 0.0)),
        atol=1e-12,
    )


def test_a_floating_root_joint_is_taken_as_it_is(tmp_path):
    world = (
        '<robot name="arm3_test"><link name="world"/><joint name="float_base" type="floating">'
        '<parent link="world"/><child link="base_link"/></joint>'
    )
    arm = load_arm(_variant(tmp_path, '<robot name="arm3_test">', world))
    assert arm.model.joint(0).name == "float_base" and arm.model.body(1).name == "base_link" and arm.n == 3
    assert arm.model.body_mass[1] == 50.0


def test_a_world_link_welded_by_a_fixed_joint_is_rejected(tmp_path):
    world = (
        '<robot name="arm3_test"><link name="world"/><joint name="weld" type="fixed">'
        '<parent link="world"/><child link="base_link"/></joint>'
    )
    (p,) = _problems(_variant(tmp_path, '<robot name="arm3_test">', world))
    assert "root link 'world'" in p and "weld (fixed)" in p


def test_malformed_urdf_names_the_line(tmp_path):
    path = _variant(tmp_path, "</robot>", "</robt>")
    (p,) = _problems(path)
    assert p.startswith(f"{path}:") and "not well-formed" in p


def test_mjcf_branch_hinge_and_missing_free_joint(tmp_path):
    path = tmp_path / "branch.xml"
    body = '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
    chain = "".join(f'<body name="l{i}" pos="0 0 1"><joint name="j{i}"/>{body}' for i in range(1, 4)) + "</body>" * 3
    path.write_text(
        f'<mujoco><worldbody><body name="base"><freejoint/>{body}'
        f'<body name="side" pos="1 0 0"><joint name="side_hinge"/>{body}</body>{chain}</body></worldbody></mujoco>'
    )
    (p,) = _problems(path, end_effector="l3")
    assert "'side_hinge' (body 'side')" in p and "off the chain" in p
    fixed = tmp_path / "fixed.xml"
    fixed.write_text(f'<mujoco><worldbody><body name="base">{body}{chain}</body></worldbody></mujoco>')
    probs = _problems(fixed, end_effector="l3")
    assert any("exactly one free joint" in p for p in probs)
