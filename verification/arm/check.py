"""Checks of a compiled free-floating arm: every problem as one sentence.

A valid arm (the shape the plant and the controller load) has one free joint, on the single child
of the world (the base, which carries no other joint), and one hinge per body along the chain from
the base to the body of the site ``eef``; no hinge off that chain; every moving body a mass > 0
and a physical inertia (principal moments > 0 obeying the triangle inequality); n in
:data:`SUPPORTED_N`.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["SUPPORTED_N", "EEF_SITE", "INERTIA_RTOL", "inertia_problem", "model_problems", "chain_bodies"]

#: numbers of arm joints (hinges) an arm may have
SUPPORTED_N = range(3, 11)
#: the site the plant and the controller read as the end effector
EEF_SITE = "eef"
#: tolerance of the inertia checks, relative to the sum of the principal moments
INERTIA_RTOL = 1e-9

_JNT = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}


def inertia_problem(moments):
    """What is wrong with principal moments (kg.m^2), or ``None`` if they are physical.

    Parameters
    ----------
    moments : array_like, shape (3,)
    """
    ev = np.sort(np.asarray(moments, dtype=float))
    tol = INERTIA_RTOL * max(float(np.sum(np.abs(ev))), 1e-300)
    if not np.all(np.isfinite(ev)) or ev[0] <= tol:
        return "a principal moment is not > 0"
    if ev[0] + ev[1] < ev[2] - tol:
        return "the largest principal moment exceeds the sum of the other two"
    return None


def _bname(m, b):
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"#{b}"


def _jname(m, j):
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"


def chain_bodies(model, eef_body):
    """Bodies from the base (body 1) down to ``eef_body``, in order (ids)."""
    out = []
    b = int(eef_body)
    while b > 0:
        out.append(b)
        b = int(model.body_parentid[b])
    return out[::-1]


def model_problems(model, path):
    """Problems of a compiled arm.

    Parameters
    ----------
    model : mujoco.MjModel
    path : str
        File name for the sentences.

    Returns
    -------
    list of str
        Empty when the arm is valid.
    """
    m = model
    p: list = []
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    types = [int(t) for t in m.jnt_type]
    tops = [b for b in range(1, m.nbody) if m.body_parentid[b] == 0]
    if len(tops) != 1:
        names = ", ".join(repr(_bname(m, b)) for b in tops) or "none"
        p.append(f"{path}: the world carries bodies {names}; exactly one free-floating base body is allowed.")
    frees = [j for j in range(m.njnt) if types[j] == free]
    if not frees or m.nbody < 2 or m.jnt_bodyid[frees[0]] != 1 or len(frees) != 1:
        where = ", ".join(f"'{_jname(m, j)}' on '{_bname(m, m.jnt_bodyid[j])}'" for j in frees) or "none"
        p.append(f"{path}: free joints {where}; exactly one free joint, on the base body, is allowed.")
    for j in range(m.njnt):
        if types[j] not in (free, hinge):
            p.append(
                f"{path}: joint '{_jname(m, j)}' is a {_JNT.get(types[j], '?')} joint; only hinges are allowed "
                "below the base."
            )
    per_body: dict = {}
    for j in range(m.njnt):
        per_body.setdefault(int(m.jnt_bodyid[j]), []).append(j)
    for b, js in per_body.items():
        if len(js) > 1:
            p.append(
                f"{path}: body '{_bname(m, b)}' carries joints {', '.join(repr(_jname(m, j)) for j in js)}; "
                "one joint per body is allowed (the base: its free joint only)."
            )
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, EEF_SITE)
    if sid < 0:
        p.append(f"{path}: there is no site '{EEF_SITE}'; the end effector is a site of that name.")
        chain = set()
    else:
        chain = set(chain_bodies(m, m.site_bodyid[sid]))
    hinges = [j for j in range(m.njnt) if types[j] == hinge]
    if sid >= 0:
        off = [j for j in hinges if int(m.jnt_bodyid[j]) not in chain]
        if off:
            names = ", ".join(f"'{_jname(m, j)}' (body '{_bname(m, m.jnt_bodyid[j])}')" for j in off)
            p.append(
                f"{path}: hinges {names} are off the chain from the base to the end effector; only a serial arm "
                "is allowed."
            )
    n = len([j for j in hinges if int(m.jnt_bodyid[j]) in chain]) if sid >= 0 else len(hinges)
    if n not in SUPPORTED_N:
        p.append(
            f"{path}: the arm has {n} hinge joints on its chain; {SUPPORTED_N.start} to {SUPPORTED_N.stop - 1} "
            "are supported."
        )
    moving = {int(m.jnt_bodyid[j]) for j in range(m.njnt)}
    for b in range(1, m.nbody):
        mass = float(m.body_mass[b])
        if b in moving and not mass > 0:
            p.append(f"{path}: body '{_bname(m, b)}' has mass {mass:g} kg; a moving body needs a mass > 0.")
        elif mass < 0:
            p.append(f"{path}: body '{_bname(m, b)}' has mass {mass:g} kg; masses must be >= 0.")
        if mass > 0:
            why = inertia_problem(m.body_inertia[b])
            if why:
                mom = ", ".join(f"{x:.6g}" for x in m.body_inertia[b])
                p.append(
                    f"{path}: body '{_bname(m, b)}' has a non-physical inertia ({mom} kg.m^2): {why}; the moments "
                    "must be > 0 and each at most the sum of the other two."
                )
    return p
