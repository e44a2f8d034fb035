"""A picture of an arm at a pose: its links, body frames, joint axes and end effector (matplotlib,
Agg backend; no OpenGL). The pose comes from MuJoCo's forward kinematics (``mj_kinematics``)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

__all__ = ["home_points", "draw_arm"]


def home_points(model, q=None):
    """Forward kinematics of the arm with the base at the origin.

    Parameters
    ----------
    model : mujoco.MjModel
        A checked arm (free base, n hinges, site ``eef``).
    q : array_like, shape (n,) or None
        Joint angles, rad; ``None`` = the home pose (``qpos0``: zeros for a URDF).

    Returns
    -------
    mujoco.MjData
        After ``mj_kinematics`` (``xpos``, ``xmat``, ``xanchor``, ``xaxis``, ``site_xpos``).
    """
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    d.qpos[:3] = 0.0
    d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    if q is not None:
        d.qpos[7:] = np.asarray(q, dtype=float)
    mujoco.mj_kinematics(model, d)
    return d


def draw_arm(model, out_png, q=None, title=None):
    """Draw the arm at a pose and save it as a PNG.

    Parameters
    ----------
    model : mujoco.MjModel
    out_png : str or Path
        File written (its folder must exist).
    q : array_like, shape (n,) or None
        Joint angles, rad; ``None`` = the home pose.
    title : str or None
        Figure title; ``None`` = the model's body count and joint count.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    m = model
    d = home_points(m, q)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "eef")
    pts = [d.xpos[b] for b in range(1, m.nbody)] + ([d.site_xpos[sid]] if sid >= 0 else [])
    allp = np.array(pts)
    span = float(np.max(np.ptp(allp, axis=0))) or 1.0
    arrow = 0.08 * span

    fig = Figure(figsize=(7, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    for b in range(2, m.nbody):
        seg = np.array([d.xpos[m.body_parentid[b]], d.xpos[b]])
        ax.plot(*seg.T, color="#555a66", lw=4, solid_capstyle="round")
    if sid >= 0:
        seg = np.array([d.xpos[m.site_bodyid[sid]], d.site_xpos[sid]])
        ax.plot(*seg.T, color="#555a66", lw=4, solid_capstyle="round")
        ax.scatter(*d.site_xpos[sid], s=80, marker="*", color="k", depthshade=False)
        ax.text(*(d.site_xpos[sid] + 0.03 * span), "eef", fontsize=8)
    for b in range(1, m.nbody):
        r = d.xmat[b].reshape(3, 3)
        for k, c in enumerate(("#d62728", "#2ca02c", "#1f77b4")):
            ax.quiver(*d.xpos[b], *(0.6 * arrow * r[:, k]), color=c, lw=0.8, arrow_length_ratio=0.2)
    for j in range(m.njnt):
        if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        p = d.xanchor[j]
        ax.scatter(*p, s=40, color="#ff7f0e", depthshade=False)
        ax.quiver(*p, *(1.5 * arrow * d.xaxis[j]), color="#ff7f0e", lw=1.5, arrow_length_ratio=0.25)
        ax.text(*(p + 0.02 * span), m.joint(j).name, fontsize=7, color="#a0522d")
    ax.scatter(*d.xpos[1], s=120, marker="s", color="#c8a040", depthshade=False)
    ax.text(*(d.xpos[1] - 0.05 * span), f"base {m.body(1).name} ({m.body_mass[1]:.4g} kg)", fontsize=8)
    centre = 0.5 * (allp.min(0) + allp.max(0))
    half = 0.6 * span
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    n = int(np.sum(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE))
    ax.set_title(title or f"{n} joints, {m.nbody - 1} bodies; frames x y z = red green blue, joint axes orange")
    out = Path(out_png)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    return out
