"""The controller's nominal model: its own MJCF, MuJoCo queries of M(q) and c(q, nu), partition.

The controller knows the arm only through this file and its measurements (it never imports the
plant). Generalised coordinates are MuJoCo's: ``qpos = [r_b (3), quat_b (4, w x y z), theta (n)]``,
``qvel = nu = [v_b (3, inertial), omega_b (3, base body frame), theta_dot (n)]``.

Dynamics do not depend on the base position (no gravity, no contacts), so the nominal model sets
``r_b = 0``.

Measured cost (MuJoCo 4.0.1, ssrms7, one core): ``mj_forward`` 2.9 us; the pieces used here
(``mj_kinematics + mj_comPos + mj_crb + mj_comVel + mj_rne``) 2.5 us and give identical M and c;
``mj_fullM`` 0.45 us. (``mj_rne`` without ``mj_comVel`` gives a wrong bias: cvel is stale.)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ._vendor.arm import DEFAULT_MODEL_FILE, MODELS_DIR
from .errors import ControllerError

__all__ = ["DEFAULT_MODEL", "NominalModel", "Partition"]

#: The bundled nominal MJCF (an identical copy of the plant's default truth model): ``models/ssrms7.xml``,
#: or the arm the FMU was built for (``_vendor/arm.py``).
DEFAULT_MODEL = MODELS_DIR / DEFAULT_MODEL_FILE


class NominalModel:
    """Nominal free-floating manipulator: a base with a free joint and a chain of n hinges.

    Parameters
    ----------
    model_file : str or Path or None
        MJCF path; ``None`` or ``""`` selects the bundled ``controller_fmu/models/ssrms7.xml``.

    Attributes
    ----------
    n : int
        Number of arm joints (hinges).
    nv : int
        Number of DOFs, ``6 + n``.
    M : ndarray, shape (nv, nv)
        Joint-space inertia of the last :meth:`update` (kg, kg.m, kg.m^2 blocks).
    c : ndarray, shape (nv,)
        Bias force ``c(q, nu)`` (Coriolis/centrifugal; no gravity) of the last :meth:`update`.
    joint_names, body_names : tuple of str
        Hinge names in chain order; body names incl. the base (not the world).

    Raises
    ------
    ControllerError
        If the file cannot be read, or is not a single free-floating base carrying hinges only.
    """

    def __init__(self, model_file=None):
        path = Path(model_file) if model_file else DEFAULT_MODEL
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except (ValueError, OSError, Exception) as exc:  # mujoco raises ValueError on bad XML
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ControllerError(f"model_file {str(path)!r} cannot be loaded ({msg})") from None
        jt = model.jnt_type
        if model.njnt < 2 or jt[0] != mujoco.mjtJoint.mjJNT_FREE or model.jnt_bodyid[0] != 1:
            raise ControllerError(f"model_file {str(path)!r}: the first joint must be the base's free joint")
        if not np.all(jt[1:] == mujoco.mjtJoint.mjJNT_HINGE):
            raise ControllerError(f"model_file {str(path)!r}: every arm joint must be a hinge")
        self.path = path
        self.model = model
        self.data = mujoco.MjData(model)  # private: never shared with anybody
        self.n = int(model.njnt - 1)
        self.nv = int(model.nv)
        self.joint_names = tuple(model.joint(i).name for i in range(1, model.njnt))
        self.body_names = tuple(model.body(i).name for i in range(1, model.nbody))
        # M and c live in one contiguous buffer so that a single np.take can permute both.
        nv = self.nv
        self._Mc = np.zeros(nv * nv + nv)
        self.M = self._Mc[: nv * nv].reshape(nv, nv)
        self.c = self._Mc[nv * nv :]
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._qpos[3] = 1.0

    # ------------------------------------------------------------------ state
    def set_state(self, q, qd, base_quat, base_omega, base_vel):
        """Write a measurement into the private MjData (base position zero).

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint angles (rad) and rates (rad/s).
        base_quat : array_like, shape (4,)
            Base attitude, scalar first; MuJoCo normalises it in the kinematics.
        base_omega : array_like, shape (3,)
            Base angular velocity in the base body frame, rad/s.
        base_vel : array_like, shape (3,)
            Base linear velocity, inertial frame, m/s.
        """
        qpos, qvel = self._qpos, self._qvel
        qpos[3:7] = base_quat
        qpos[7:] = q
        qvel[0:3] = base_vel
        qvel[3:6] = base_omega
        qvel[6:] = qd

    def compute(self):
        """M and c at the state last set (kinematics, comPos, CRB, comVel, RNE; no integration)."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, self.c)
        mujoco.mj_fullM(m, d, self.M)

    def update(self, q, qd, base_quat, base_omega, base_vel):
        """:meth:`set_state` then :meth:`compute`; returns the internal ``(M, c)`` (not copies)."""
        self.set_state(q, qd, base_quat, base_omega, base_vel)
        self.compute()
        return self.M, self.c

    # ------------------------------------------------------- convenience (copies)
    def mass_matrix(self, q, base_quat=(1.0, 0.0, 0.0, 0.0)):
        """Joint-space inertia M(q), shape (nv, nv), a copy."""
        z = np.zeros(3)
        self.update(q, np.zeros(self.n), base_quat, z, z)
        return self.M.copy()

    def bias(self, q, qd, base_quat=(1.0, 0.0, 0.0, 0.0), base_omega=(0, 0, 0), base_vel=(0, 0, 0)):
        """Bias force c(q, nu), shape (nv,), a copy."""
        self.update(q, qd, base_quat, base_omega, base_vel)
        return self.c.copy()

    def site_id(self, name="eef"):
        """MuJoCo id of a site (``ControllerError`` if the model has none of that name)."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ControllerError(f"site {name!r} not in model_file {str(self.path)!r}")
        return sid


@dataclass(frozen=True)
class Partition:
    """Index sets of the actuated / unactuated split of nu (docs/design.md §4.1).

    Attributes
    ----------
    n : int
        Number of arm joints.
    passive : ndarray of int, shape (n_p,)
        0-based joint indices of the free-swinging joints (ascending).
    active : ndarray of int, shape (n_a,)
        0-based joint indices of the healthy joints (ascending).
    a : ndarray of int, shape (n_a,)
        DOF indices of the active joints (``6 + active``).
    u : ndarray of int, shape (6 + n_p,)
        DOF indices of the unactuated velocities ``[v_b, omega_b, theta_dot_P]``
        (``0..5, 6 + passive``).
    """

    n: int
    passive: np.ndarray
    active: np.ndarray
    a: np.ndarray
    u: np.ndarray

    @classmethod
    def from_mask(cls, free_swinging) -> Partition:
        """Partition from one bool per joint (True = passive)."""
        mask = np.asarray(free_swinging, dtype=bool)
        passive = np.flatnonzero(mask)
        active = np.flatnonzero(~mask)
        return cls(
            n=int(mask.size),
            passive=passive,
            active=active,
            a=6 + active,
            u=np.concatenate([np.arange(6), 6 + passive]),
        )

    @property
    def n_a(self) -> int:
        return int(self.active.size)

    @property
    def n_p(self) -> int:
        return int(self.passive.size)

    @property
    def n_u(self) -> int:
        return int(self.u.size)

    def passive_rows(self) -> np.ndarray:
        """Rows of ``nu_u`` that hold the passive joint rates, shape (n_p,)."""
        return 6 + np.arange(self.n_p)
