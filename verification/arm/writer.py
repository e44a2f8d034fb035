"""MJCF text of a compiled free-floating arm, every number at full precision.

``MjSpec.to_xml`` (MuJoCo 4.1) writes 6 significant digits, which moves a joint of a 7 m boom by
micrometres; this writer writes the compiled model's own numbers (``repr``, 17 digits), so that
MuJoCo reads the text back to the same model to the last bits. The physics options are the
plant's (zero gravity, contacts and constraints off, RK4 at 1 ms); geoms are visual capsules
between joint origins, massless and without contacts.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

__all__ = ["mjcf_text"]

_HEAD = """<mujoco model={model}>
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable" constraint="disable" gravity="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1" mass="0" rgba="0.75 0.75 0.8 1"/>
  </default>
  <worldbody>
"""


def _v(a):
    return " ".join(repr(float(x)) for x in np.asarray(a, dtype=float).ravel())


def _name(m, obj, i):
    n = mujoco.mj_id2name(m, obj, i)
    return f" name={quoteattr(n)}" if n else ""


def _joint(m, j):
    name = _name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
        return f"<freejoint{name}/>"
    if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
        kind = {1: "ball", 2: "slide"}.get(int(m.jnt_type[j]), "hinge")
        return f'<joint{name} type="{kind}" pos="{_v(m.jnt_pos[j])}" axis="{_v(m.jnt_axis[j])}"/>'
    d = m.jnt_dofadr[j]
    attrs = [f'type="hinge" pos="{_v(m.jnt_pos[j])}" axis="{_v(m.jnt_axis[j])}"']
    q0 = m.qpos0[m.jnt_qposadr[j]]
    if q0 != 0:
        attrs.append(f'ref="{q0!r}"')
    if m.jnt_limited[j]:
        attrs.append(f'limited="true" range="{_v(m.jnt_range[j])}"')
    else:
        attrs.append('limited="false"')
    if m.jnt_actfrclimited[j]:
        attrs.append(f'actuatorfrclimited="true" actuatorfrcrange="{_v(m.jnt_actfrcrange[j])}"')
    for attr, val in (
        ("armature", m.dof_armature[d]),
        ("damping", m.dof_damping[d]),
        ("frictionloss", m.dof_frictionloss[d]),
        ("stiffness", m.jnt_stiffness[j]),
    ):
        attrs.append(f'{attr}="{float(val)!r}"')
    return f"<joint{name} {' '.join(attrs)}/>"


def mjcf_text(model, name="arm"):
    """MJCF of ``model`` (bodies, inertials, joints, sites) at full precision.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled tree (one body per level of nesting as in the model).
    name : str
        The ``<mujoco model>`` name.

    Returns
    -------
    str
    """
    m = model
    kids: dict = {}
    for b in range(1, m.nbody):
        kids.setdefault(int(m.body_parentid[b]), []).append(b)
    lines = [_HEAD.format(model=quoteattr(name))]

    def body(b, ind):
        pad = "  " * ind
        lines.append(
            f'{pad}<body{_name(m, mujoco.mjtObj.mjOBJ_BODY, b)} pos="{_v(m.body_pos[b])}" quat="{_v(m.body_quat[b])}">'
        )
        lines.append(
            f'{pad}  <inertial pos="{_v(m.body_ipos[b])}" quat="{_v(m.body_iquat[b])}" '
            f'mass="{float(m.body_mass[b])!r}" diaginertia="{_v(m.body_inertia[b])}"/>'
        )
        for j in range(m.jnt_bodyid.size):
            if m.jnt_bodyid[j] == b:
                lines.append(f"{pad}  {_joint(m, j)}")
        ends = [m.body_pos[c] for c in kids.get(b, [])]
        ends += [m.site_pos[s] for s in range(m.nsite) if m.site_bodyid[s] == b]
        for e in ends:
            if float(np.linalg.norm(e)) > 1e-9:
                size = max(0.01, 0.02 * float(np.linalg.norm(e)))
                lines.append(f'{pad}  <geom type="capsule" fromto="0 0 0 {_v(e)}" size="{size!r}"/>')
        for s in range(m.nsite):
            if m.site_bodyid[s] == b:
                lines.append(
                    f'{pad}  <site{_name(m, mujoco.mjtObj.mjOBJ_SITE, s)} pos="{_v(m.site_pos[s])}" '
                    f'quat="{_v(m.site_quat[s])}" size="{float(m.site_size[s][0])!r}"/>'
                )
        for c in kids.get(b, []):
            body(c, ind + 1)
        lines.append(f"{pad}</body>")

    for b in kids.get(0, []):
        body(b, 2)
    lines.append("  </worldbody>\n</mujoco>\n")
    return "\n".join(lines)
