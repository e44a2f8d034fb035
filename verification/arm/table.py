"""The joint table of an arm: joints (axes, parent/child, limits, ratings) and bodies (masses,
inertias), as data and as markdown.

Units: m, kg, kg.m^2, rad (limits), N.m (effort rating), rad/s (velocity rating).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

__all__ = ["JointRow", "BodyRow", "ArmTable", "arm_table"]


@dataclass(frozen=True)
class JointRow:
    """One hinge, in DOF order (joint i is DOF 6 + i, 1-based ``index``).

    Attributes
    ----------
    axis : tuple of float, shape (3,)
        Unit axis in the child body's frame.
    lower, upper : float or None
        Position limits, rad (``None``: unlimited).
    effort, velocity : float or None
        Ratings: N.m and rad/s (``None``: not stated by the file).
    """

    index: int
    name: str
    parent: str
    child: str
    axis: tuple
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class BodyRow:
    """One body, base first (MuJoCo order, the world excluded).

    Attributes
    ----------
    mass : float
        kg.
    com : tuple of float, shape (3,)
        Centre of mass in the body frame, m.
    principal : tuple of float, shape (3,)
        Principal moments about the COM, kg.m^2.
    inertia : tuple of tuple of float, shape (3, 3)
        Inertia tensor about the COM in the body frame, kg.m^2.
    """

    name: str
    mass: float
    com: tuple
    principal: tuple
    inertia: tuple


@dataclass(frozen=True)
class ArmTable:
    """Joints and bodies of an arm, with its total mass (kg) and source file."""

    source: str
    joints: tuple
    bodies: tuple
    total_mass: float

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.joints)

    def as_dict(self) -> dict:
        """Plain data (JSON-ready: ``None`` for absent values)."""
        return {
            "source": self.source,
            "n": self.n,
            "total_mass_kg": self.total_mass,
            "joints": [asdict(j) for j in self.joints],
            "bodies": [asdict(b) for b in self.bodies],
        }

    def to_markdown(self) -> str:
        """Two markdown tables: joints (limits in deg) and bodies."""

        def num(x, fmt="{:.4g}"):
            return "-" if x is None else fmt.format(x)

        out = [
            f"Arm `{self.source}`: n = {self.n} joints, total mass {self.total_mass:.6g} kg.",
            "",
            "| # | joint | parent | child | axis (child frame) | lower (deg) | upper (deg) | effort (N.m) "
            "| velocity (rad/s) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for j in self.joints:
            ax = " ".join(f"{a:.4g}" for a in j.axis)
            lo = None if j.lower is None else math.degrees(j.lower)
            hi = None if j.upper is None else math.degrees(j.upper)
            out.append(
                f"| {j.index} | {j.name} | {j.parent} | {j.child} | ({ax}) | {num(lo, '{:.1f}')} | "
                f"{num(hi, '{:.1f}')} | {num(j.effort)} | {num(j.velocity)} |"
            )
        out += [
            "",
            "| body | mass (kg) | COM (m, body frame) | principal inertia (kg.m^2) |",
            "| --- | --- | --- | --- |",
        ]
        for b in self.bodies:
            com = " ".join(f"{c:.4g}" for c in b.com)
            pr = " ".join(f"{c:.6g}" for c in b.principal)
            out.append(f"| {b.name} | {b.mass:.6g} | ({com}) | ({pr}) |")
        return "\n".join(out) + "\n"


def _quat_mat(q):
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(q, dtype=float))
    return r.reshape(3, 3)


def arm_table(model, source, ratings=None):
    """The joint table of a compiled arm.

    Parameters
    ----------
    model : mujoco.MjModel
        A checked arm (free base, then hinges).
    source : str
        File name shown in the table.
    ratings : dict or None
        ``{joint name: (effort N.m or None, velocity rad/s or None)}`` (URDF ``<limit>``); without
        an entry, the effort is the joint's ``actuatorfrcrange`` when limited, the velocity ``None``.
    """
    m = model
    ratings = ratings or {}
    joints = []
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    for j in range(m.njnt):
        if m.jnt_type[j] != hinge:
            continue
        name = m.joint(j).name
        b = int(m.jnt_bodyid[j])
        eff, vel = ratings.get(name, (None, None))
        if name not in ratings and m.jnt_actfrclimited[j]:
            eff = float(np.max(np.abs(m.jnt_actfrcrange[j])))
        lim = bool(m.jnt_limited[j])
        joints.append(
            JointRow(
                index=len(joints) + 1,
                name=name,
                parent=m.body(int(m.body_parentid[b])).name,
                child=m.body(b).name,
                axis=tuple(float(a) for a in m.jnt_axis[j]),
                lower=float(m.jnt_range[j][0]) if lim else None,
                upper=float(m.jnt_range[j][1]) if lim else None,
                effort=eff,
                velocity=vel,
            )
        )
    bodies = []
    for b in range(1, m.nbody):
        r = _quat_mat(m.body_iquat[b])
        tensor = r @ np.diag(m.body_inertia[b]) @ r.T
        bodies.append(
            BodyRow(
                name=m.body(b).name,
                mass=float(m.body_mass[b]),
                com=tuple(float(c) for c in m.body_ipos[b]),
                principal=tuple(float(c) for c in m.body_inertia[b]),
                inertia=tuple(tuple(float(c) for c in row) for row in tensor),
            )
        )
    return ArmTable(
        source=str(source), joints=tuple(joints), bodies=tuple(bodies), total_mass=float(np.sum(m.body_mass))
    )
