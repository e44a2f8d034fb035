"""Loading and validating MJCF arms on a free-floating base; truth-model scaling.

A valid plant model has exactly one ``freejoint``, on the root body (the single child of the
world, called the base, that carries every other body), and only hinge joints elsewhere.
"""

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ._vendor.arm import DEFAULT_MODEL_FILE, MODELS_DIR
from .errors import PlantError

__all__ = [
    "DEFAULT_MODEL",
    "ModelInfo",
    "resolve_model_file",
    "load_model",
    "describe_model",
    "apply_plant_options",
    "scale_mass_properties",
]

#: the bundled default model: ``models/ssrms7.xml``, or the arm the FMU was built for (``_vendor/arm.py``)
DEFAULT_MODEL = str(MODELS_DIR / DEFAULT_MODEL_FILE)


@dataclass(frozen=True)
class ModelInfo:
    """Structure of a plant model.

    Attributes
    ----------
    n_joints : int
        Number of arm (hinge) joints n.
    body_names : tuple of str
        Bodies in MuJoCo order, base first (the world excluded); one entry per
        ``link_mass_scale``/``link_inertia_scale`` element.
    joint_names : tuple of str
        Hinge joint names in DOF order (joint i is DOF 6 + i).
    """

    n_joints: int
    body_names: tuple
    joint_names: tuple


def resolve_model_file(model_file=None):
    """Path of the MJCF to load: ``None`` or ``""`` gives the bundled default model (:data:`DEFAULT_MODEL`).

    Raises
    ------
    PlantError
        If ``model_file`` is not a string/path or the file does not exist.
    """
    if model_file is None or model_file == "":
        return DEFAULT_MODEL
    if not isinstance(model_file, (str, Path)):
        raise PlantError(f"model_file: must be a path string or None, got {type(model_file).__name__}")
    path = Path(model_file)
    if not path.is_file():
        raise PlantError(f"model_file: MJCF file '{model_file}' does not exist")
    return str(path)


def _validate(model, path):
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    types = np.asarray(model.jnt_type)
    nfree = int(np.sum(types == free))
    if nfree != 1:
        raise PlantError(f"model_file: '{path}' must have exactly one freejoint (on the base), has {nfree}")
    if types[0] != free or model.jnt_bodyid[0] != 1 or model.body_parentid[1] != 0:
        raise PlantError(f"model_file: '{path}': the freejoint must be on the root body (first child of the world)")
    if np.any(np.asarray(model.body_rootid[1:]) != 1):
        raise PlantError(f"model_file: '{path}': every body must hang from the free base (one tree under the world)")
    if np.any(types[1:] != hinge):
        bad = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
            for j in range(1, model.njnt)
            if types[j] != hinge
        ]
        raise PlantError(f"model_file: '{path}': only hinge joints allowed after the freejoint, got {bad}")
    if model.njnt < 2:
        raise PlantError(f"model_file: '{path}' has no hinge joint; at least one arm joint is required")
    if np.any(np.asarray(model.jnt_bodyid[1:]) == 1):
        raise PlantError(f"model_file: '{path}': the base body may carry only the freejoint")
    if model.body_mass[1] <= 0:
        raise PlantError(f"model_file: '{path}': the base body needs a positive mass")


def load_model(model_file=None):
    """Load and validate an MJCF arm on a free base.

    Parameters
    ----------
    model_file : str or None
        MJCF path; ``None`` or ``""`` = bundled ``plant/models/ssrms7.xml``.

    Returns
    -------
    mujoco.MjModel
        The compiled nominal model (options as in the file).

    Raises
    ------
    PlantError
        Missing, unreadable, malformed or structurally unsuitable file; the message names it.
    """
    path = resolve_model_file(model_file)
    try:
        model = mujoco.MjModel.from_xml_path(path)
    except Exception as exc:  # mujoco raises ValueError with a multi-line message
        first = " ".join(str(exc).split())
        raise PlantError(f"model_file: cannot load MJCF '{path}': {first}") from None
    _validate(model, path)
    return model


def describe_model(model_file=None):
    """Structure of a plant model (see :class:`ModelInfo`).

    Parameters
    ----------
    model_file : str or None
        MJCF path; ``None`` or ``""`` = bundled default.
    """
    m = load_model(model_file)
    bodies = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(1, m.nbody))
    joints = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(1, m.njnt))
    return ModelInfo(n_joints=m.njnt - 1, body_names=bodies, joint_names=joints)


def apply_plant_options(model, step_size):
    """Set the plant physics options in place: RK4 at ``step_size`` s, zero gravity,
    contacts, constraints and actuators disabled (the plant applies joint torques itself),
    no automatic reset on divergence (the simulator detects it)."""
    model.opt.timestep = step_size
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    model.opt.gravity[:] = 0.0
    D = mujoco.mjtDisableBit
    model.opt.disableflags |= int(
        D.mjDSBL_CONTACT | D.mjDSBL_CONSTRAINT | D.mjDSBL_GRAVITY | D.mjDSBL_ACTUATION | D.mjDSBL_AUTORESET
    )
    return model


def scale_mass_properties(model, mass_scale, inertia_scale):
    """Scale body masses and principal inertias in place (truth model) and refresh constants.

    Parameters
    ----------
    model : mujoco.MjModel
        Model to modify (not the file: the nominal MJCF on disk is never touched).
    mass_scale, inertia_scale : array_like, shape (nbody - 1,)
        Factors per body, base first (MuJoCo body order, world excluded).
    """
    ms = np.asarray(mass_scale, dtype=float)
    js = np.asarray(inertia_scale, dtype=float)
    model.body_mass[1:] = model.body_mass[1:] * ms
    model.body_inertia[1:] = model.body_inertia[1:] * js[:, None]
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)  # subtree masses etc. follow the new masses
    return model
