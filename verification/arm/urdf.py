"""URDF to a free-floating MuJoCo spec, as MuJoCo 4.1 reads URDF.

MuJoCo's URDF reader fuses a root link that has no joint into the world (its mass is lost), fuses
fixed-joint links into their parent (``fusestatic`` is "true" for URDF) and fails on a collision
mesh it cannot open. This module therefore

* parses the URDF itself (``xml.etree``) and collects every problem as one sentence;
* gives the root link a ``floating`` joint from a ``world`` link (MuJoCo turns it into a free
  joint), unless the URDF already has ``world`` -> floating -> base;
* strips every ``<visual>`` and ``<collision>`` (the plant has no contacts) and warns for each
  mesh that MuJoCo could not have opened;
* reads the cleaned text with ``fusestatic="false"`` so that the end-effector link still exists,
  puts the site ``eef`` at its origin, then lets MuJoCo's compiler fuse the static links
  (the site moves with them into the moving parent).

Units: SI (m, kg, kg.m^2, rad, N.m, rad/s).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .check import SUPPORTED_N, inertia_problem

__all__ = [
    "HINGE_TYPES",
    "UrdfLink",
    "UrdfJoint",
    "UrdfRobot",
    "ChainPlan",
    "parse_urdf",
    "plan_chain",
    "urdf_spec",
]

#: URDF joint types that become a MuJoCo hinge
HINGE_TYPES = ("revolute", "continuous")
_KNOWN_TYPES = ("revolute", "continuous", "fixed", "prismatic", "planar", "floating", "spherical")
#: name of the free joint given to a root link without one
FREE_JOINT_NAME = "base_free"


@dataclass(frozen=True)
class UrdfLink:
    """One ``<link>``: mass (kg, 0 without ``<inertial>``), inertia about the COM (kg.m^2, 3x3, in
    the inertial frame) and the mesh file names of its visuals and collisions."""

    name: str
    mass: float
    inertia: np.ndarray
    meshes: tuple


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>``: origin (m, rad rpy), axis (unit, child frame), limits (rad; N.m; rad/s;
    ``None`` where absent) and dynamics (N.m.s/rad, N.m)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    axis: tuple
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    damping: float
    friction: float
    mimic: bool


@dataclass(frozen=True)
class UrdfRobot:
    """A parsed URDF: links by name, joints in file order, the root link (``None`` if not unique)."""

    name: str
    links: dict
    joints: tuple
    root: str | None


@dataclass(frozen=True)
class ChainPlan:
    """The free-floating reading of a URDF.

    Attributes
    ----------
    base : str
        Link that carries the free joint.
    end_effector : str
        Link whose origin is the site ``eef``.
    chain : tuple of UrdfJoint
        Hinges from the base to the end effector, in order.
    add_floating : bool
        True when a ``world`` link and a floating joint are added to the root.
    """

    base: str
    end_effector: str
    chain: tuple
    add_floating: bool


def _floats(text, n, what, where, problems):
    try:
        vals = tuple(float(x) for x in text.split())
    except ValueError:
        vals = ()
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        problems.append(f"{where}: {what} '{text}' must be {n} finite numbers.")
        return None
    return vals


def _num(el, attr, where, problems, default=None):
    raw = el.get(attr) if el is not None else None
    if raw is None:
        return default
    v = _floats(raw, 1, attr, where, problems)
    return None if v is None else v[0]


def _origin(el, where, problems):
    o = el.find("origin")
    xyz = _floats(o.get("xyz", "0 0 0"), 3, "<origin xyz>", where, problems) if o is not None else None
    rpy = _floats(o.get("rpy", "0 0 0"), 3, "<origin rpy>", where, problems) if o is not None else None
    return xyz or (0.0, 0.0, 0.0), rpy or (0.0, 0.0, 0.0)


def _link(el, path, problems):
    name = el.get("name", "")
    where = f"{path}: link '{name}'"
    meshes = tuple(dict.fromkeys(m.get("filename", "") for m in el.iter("mesh")))
    inertial = el.find("inertial")
    if inertial is None:
        return UrdfLink(name, 0.0, np.zeros((3, 3)), meshes)
    m_el = inertial.find("mass")
    mass = _num(m_el, "value", where + " <mass>", problems, default=None)
    if mass is None:
        if m_el is None or m_el.get("value") is None:
            problems.append(f"{where}: <inertial> has no <mass value>; a mass in kg (> 0) is required.")
        mass = 0.0
    elif mass < 0:
        problems.append(f"{where}: mass {mass:g} kg is negative; masses must be > 0.")
    i_el = inertial.find("inertia")
    comps = {}
    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        comps[k] = _num(i_el, k, where + " <inertia>", problems, default=0.0) or 0.0
    inertia = np.array(
        [
            [comps["ixx"], comps["ixy"], comps["ixz"]],
            [comps["ixy"], comps["iyy"], comps["iyz"]],
            [comps["ixz"], comps["iyz"], comps["izz"]],
        ]
    )
    return UrdfLink(name, float(mass), inertia, meshes)


def _joint(el, path, problems):
    name = el.get("name", "")
    jtype = el.get("type", "")
    where = f"{path}: joint '{name}'"
    parent = el.find("parent")
    child = el.find("child")
    pname = parent.get("link", "") if parent is not None else ""
    cname = child.get("link", "") if child is not None else ""
    if not pname or not cname:
        problems.append(f"{where}: needs <parent link> and <child link>; both name a link of the file.")
    xyz, rpy = _origin(el, where, problems)
    ax_el = el.find("axis")
    axis = _floats(ax_el.get("xyz", "1 0 0"), 3, "<axis xyz>", where, problems) if ax_el is not None else None
    axis = axis or (1.0, 0.0, 0.0)
    lim = el.find("limit")
    dyn = el.find("dynamics")
    return UrdfJoint(
        name=name,
        type=jtype,
        parent=pname,
        child=cname,
        xyz=xyz,
        rpy=rpy,
        axis=axis,
        lower=_num(lim, "lower", where + " <limit>", problems),
        upper=_num(lim, "upper", where + " <limit>", problems),
        effort=_num(lim, "effort", where + " <limit>", problems),
        velocity=_num(lim, "velocity", where + " <limit>", problems),
        damping=_num(dyn, "damping", where + " <dynamics>", problems, default=0.0) or 0.0,
        friction=_num(dyn, "friction", where + " <dynamics>", problems, default=0.0) or 0.0,
        mimic=el.find("mimic") is not None,
    )


def parse_urdf(path):
    """Parse a URDF file into a :class:`UrdfRobot` and the problems found on the way.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    robot : UrdfRobot or None
        ``None`` when the file cannot be read or parsed at all.
    root_el : xml.etree.ElementTree.Element or None
        The parsed ``<robot>`` element (for :func:`urdf_spec`).
    problems : list of str
        One sentence each, naming the file and the element.
    """
    path = str(path)
    problems: list = []
    try:
        root_el = ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        problems.append(f"{path}:{line}:{col}: the URDF is not well-formed XML ({exc.msg}); fix the element there.")
        return None, None, problems
    except OSError as exc:
        problems.append(f"{path}: cannot be read ({exc.strerror}); give an existing URDF or MJCF file.")
        return None, None, problems
    if root_el.tag != "robot":
        problems.append(f"{path}: the top element is <{root_el.tag}>; a URDF has <robot>.")
        return None, None, problems
    links: dict = {}
    for el in root_el.findall("link"):
        lk = _link(el, path, problems)
        if not lk.name:
            problems.append(f"{path}: a <link> has no name; every link needs a unique name.")
        elif lk.name in links:
            problems.append(f"{path}: link '{lk.name}' is defined twice; link names must be unique.")
        else:
            links[lk.name] = lk
    joints = []
    seen: dict = {}
    for el in root_el.findall("joint"):
        jt = _joint(el, path, problems)
        if not jt.name:
            problems.append(f"{path}: a <joint> has no name; every joint needs a unique name.")
        elif jt.name in seen:
            problems.append(f"{path}: joint '{jt.name}' is defined twice; joint names must be unique.")
        seen[jt.name] = jt
        for role, ln in (("parent", jt.parent), ("child", jt.child)):
            if ln and ln not in links:
                problems.append(
                    f"{path}: joint '{jt.name}' names {role} link '{ln}', which is not a <link> of the file."
                )
        joints.append(jt)
    children = {j.child for j in joints}
    roots = [n for n in links if n not in children]
    if not links:
        problems.append(f"{path}: the URDF has no <link>; an arm needs a base link and its chain.")
    elif not roots:
        problems.append(f"{path}: every link is the child of a joint (a loop); one root link (the base) is required.")
    elif len(roots) > 1:
        problems.append(
            f"{path}: links {', '.join(repr(r) for r in roots)} have no parent joint; exactly one root link "
            "(the free-floating base) is allowed."
        )
    robot = UrdfRobot(root_el.get("name", ""), links, tuple(joints), roots[0] if len(roots) == 1 else None)
    return robot, root_el, problems


def _check_joint(j, path, on_chain, problems, warnings):
    where = f"{path}: joint '{j.name}'"
    if j.type not in _KNOWN_TYPES:
        problems.append(f"{where} has type '{j.type}'; allowed are revolute and continuous (and fixed links).")
        return
    if j.type in ("prismatic", "planar", "spherical"):
        problems.append(
            f"{where} is {j.type}; only revolute and continuous joints (hinges) and fixed joints are allowed."
        )
        return
    if j.mimic:
        problems.append(f"{where} has <mimic>; coupled joints are not allowed, every hinge is driven on its own.")
    if j.damping != 0.0 or j.friction != 0.0:
        problems.append(
            f"{where} has <dynamics damping='{j.damping:g}' friction='{j.friction:g}'>; remove it (0 is allowed) and "
            "give the joint's friction through the plant's friction_viscous / friction_coulomb parameters."
        )
    if j.type not in HINGE_TYPES:
        return
    if float(np.linalg.norm(j.axis)) < 1e-12:
        problems.append(f"{where} has a zero <axis>; a hinge needs a non-zero axis.")
    if j.type == "revolute":
        if j.lower is None or j.upper is None or not j.lower < j.upper:
            problems.append(
                f"{where} is revolute with limits lower={j.lower} upper={j.upper} rad; it needs lower < upper "
                "(or type continuous)."
            )
    for attr, unit in (("effort", "N.m"), ("velocity", "rad/s")):
        v = getattr(j, attr)
        if v is not None and v <= 0:
            problems.append(f"{where}: <limit {attr}> is {v:g} {unit}; a rating must be > 0.")
        elif v is None and on_chain:
            warnings.append(f"{where}: no <limit {attr}>; the arm's {attr} rating of this joint is unknown.")


def _default_end_effector(robot, kids):
    """The leaf reached through the most hinges (then the most joints); None if that is a tie."""
    best = []

    def walk(link, hinges, depth):
        nxt = kids.get(link, [])
        if not nxt:
            best.append((hinges, depth, link))
        for j in nxt:
            walk(j.child, hinges + (j.type in HINGE_TYPES), depth + 1)

    walk(robot.root, 0, 0)
    top = max(best)[:2]
    tied = [b[2] for b in best if b[:2] == top]
    return tied[0] if len(tied) == 1 else None, tied


def plan_chain(robot, path, end_effector=None):
    """Check a parsed URDF for a free-floating serial arm and plan its MuJoCo reading.

    Parameters
    ----------
    robot : UrdfRobot
    path : str
        File name for the sentences.
    end_effector : str or None
        Link that carries the site ``eef``; ``None`` = the last link of the chain (the leaf
        reached through the most hinges).

    Returns
    -------
    plan : ChainPlan or None
        ``None`` when a problem prevents a reading.
    problems, warnings : list of str
    """
    problems: list = []
    warnings: list = []
    if robot.root is None:
        return None, problems, warnings
    kids: dict = {}
    parent_of: dict = {}
    for j in robot.joints:
        if j.child in parent_of:
            problems.append(
                f"{path}: link '{j.child}' is the child of joints '{parent_of[j.child].name}' and '{j.name}' "
                "(a closed chain); each link may have one parent joint."
            )
            continue
        parent_of[j.child] = j
        kids.setdefault(j.parent, []).append(j)
    if problems:
        return None, problems, warnings
    root = robot.root
    add_floating = True
    base = root
    root_joints = kids.get(root, [])
    floating_root = [j for j in root_joints if j.type == "floating"]
    if root == "world" or floating_root:
        if len(root_joints) != 1 or not floating_root or robot.links[root].mass != 0.0:
            problems.append(
                f"{path}: root link '{root}' must be a massless link with exactly one floating joint to the base "
                f"(found {', '.join(f'{j.name} ({j.type})' for j in root_joints) or 'no joint'}); "
                "or leave the root without a world link and freeswing makes it the free-floating base."
            )
            return None, problems, warnings
        add_floating = False
        base = floating_root[0].child
    elif "world" in robot.links:
        problems.append(f"{path}: link 'world' is not the root; MuJoCo reserves that name for the world.")
    for j in robot.joints:
        if j.type == "floating" and not (not add_floating and j is floating_root[0]):
            problems.append(
                f"{path}: joint '{j.name}' is floating below the root; only the base may float (one floating "
                "joint from a massless root link 'world')."
            )
    if end_effector is None:
        end_effector, tied = _default_end_effector(robot, kids)
        if end_effector is None:
            problems.append(
                f"{path}: the chain ends in several links ({', '.join(repr(t) for t in tied)}); name the end "
                "effector with --end-effector LINK."
            )
            return None, problems, warnings
    elif end_effector not in robot.links:
        problems.append(f"{path}: end effector '{end_effector}' is not a link of the file; name one of its links.")
        return None, problems, warnings
    chain_joints = []
    link = end_effector
    while link in parent_of and link != base:
        chain_joints.append(parent_of[link])
        link = parent_of[link].parent
    if link != base:
        problems.append(
            f"{path}: end effector '{end_effector}' does not hang below the base '{base}'; name a link there."
        )
        return None, problems, warnings
    chain_joints.reverse()
    on_chain = {j.name for j in chain_joints}
    hinges = tuple(j for j in chain_joints if j.type in HINGE_TYPES)
    for j in robot.joints:
        if not add_floating and j is floating_root[0]:
            continue
        _check_joint(j, path, j.name in on_chain, problems, warnings)
        if j.type in HINGE_TYPES and j.name not in on_chain:
            problems.append(
                f"{path}: joint '{j.name}' ({j.type}, child '{j.child}') is off the chain from '{base}' to "
                f"'{end_effector}'; only a serial arm is allowed (remove grippers and second arms, or fix them)."
            )
    moving = [base] + [j.child for j in hinges]
    # masses and inertias: per link, then per moving body (a link with its fixed-joint links fused in)
    for lk in robot.links.values():
        ev = np.linalg.eigvalsh(lk.inertia)
        why = inertia_problem(ev) if lk.mass > 0 else None
        if why:
            problems.append(
                f"{path}: link '{lk.name}' has a non-physical inertia (principal moments "
                f"{', '.join(f'{e:.6g}' for e in ev)} kg.m^2): {why}; the moments must be > 0 and each at most "
                "the sum of the other two."
            )
        elif lk.mass == 0 and np.any(lk.inertia) and lk.name not in moving:
            problems.append(f"{path}: link '{lk.name}' has mass 0 but a non-zero inertia; give it a mass > 0.")
        for mesh in lk.meshes:
            if _mesh_unreadable(mesh, path):
                warnings.append(
                    f"{path}: link '{lk.name}': mesh '{mesh}' is dropped (MuJoCo cannot open it); the physics "
                    "uses the <inertial> only."
                )
    n_moving = sum(j.type != "fixed" for j in chain_joints)
    if n_moving not in SUPPORTED_N:
        problems.append(
            f"{path}: the chain from '{base}' to '{end_effector}' has {n_moving} hinge joints; "
            f"{SUPPORTED_N.start} to {SUPPORTED_N.stop - 1} are supported."
        )
    for body in moving:
        total = _fused_mass(body, robot, kids)
        if not total > 0:
            problems.append(
                f"{path}: link '{body}' moves (base or hinge child) but has no mass, even with its fixed links; "
                "each moving body needs a mass > 0."
            )
    plan = ChainPlan(base=base, end_effector=end_effector, chain=hinges, add_floating=add_floating)
    return plan, problems, warnings


def _fused_mass(link, robot, kids):
    total = robot.links[link].mass
    for j in kids.get(link, []):
        if j.type == "fixed":
            total += _fused_mass(j.child, robot, kids)
    return total


def _mesh_unreadable(mesh, path):
    if mesh.startswith("package://") or mesh.lower().endswith(".dae") or "://" in mesh:
        return True
    p = Path(mesh)
    return not (p if p.is_absolute() else Path(path).resolve().parent / p).is_file()


def urdf_spec(root_el, plan):
    """The cleaned URDF text read by MuJoCo into an ``MjSpec`` with the site ``eef``.

    Parameters
    ----------
    root_el : xml.etree.ElementTree.Element
        The ``<robot>`` element of :func:`parse_urdf` (not modified).
    plan : ChainPlan

    Returns
    -------
    mujoco.MjSpec
        ``compiler.fusestatic`` set to True again, ready to compile.
    """
    import copy

    import mujoco

    robot = copy.deepcopy(root_el)
    for tag in ("mujoco", "gazebo", "transmission"):
        for el in robot.findall(tag):
            robot.remove(el)
    for link in robot.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    ext = ET.Element("mujoco")
    ET.SubElement(ext, "compiler", {"angle": "radian", "fusestatic": "false", "discardvisual": "true"})
    robot.insert(0, ext)
    if plan.add_floating:
        ET.SubElement(robot, "link", {"name": "world"})
        jf = ET.SubElement(robot, "joint", {"name": FREE_JOINT_NAME, "type": "floating"})
        ET.SubElement(jf, "parent", {"link": "world"})
        ET.SubElement(jf, "child", {"link": plan.base})
    spec = mujoco.MjSpec.from_string(ET.tostring(robot, encoding="unicode"))
    spec.body(plan.end_effector).add_site(name="eef")
    spec.compiler.fusestatic = True
    return spec
