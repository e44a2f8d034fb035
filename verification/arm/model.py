"""Reading a user's arm (URDF or MJCF) into a checked free-floating MuJoCo model.

:func:`read_arm` never raises on bad input: it returns an :class:`ArmImport` with every problem
(one sentence each: the file, the element, what is allowed) and every warning. :func:`load_arm`
raises :class:`ArmError` (exit code 2) with all of them. The model of a valid import is compiled
from :attr:`ArmImport.mjcf`, the text written for the plant and the controller, so what was
checked is what they load.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco

from ..errors import FreeswingInputError
from .check import EEF_SITE, model_problems
from .table import ArmTable, arm_table
from .urdf import HINGE_TYPES, parse_urdf, plan_chain, urdf_spec
from .writer import mjcf_text

__all__ = ["ArmError", "ArmImport", "read_arm", "load_arm"]


class ArmError(FreeswingInputError):
    """An arm file that is not a valid free-floating serial arm; ``problems`` holds every sentence."""

    def __init__(self, problems):
        self.problems = tuple(problems)
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class ArmImport:
    """The result of reading an arm file.

    Attributes
    ----------
    path : str
        The file read.
    kind : str
        ``"urdf"`` or ``"mjcf"``.
    model : mujoco.MjModel or None
        The compiled arm (``None`` when a problem prevented it).
    mjcf : str or None
        MJCF text of the arm (full precision; free base ``qpos[0:7]``, hinges ``qpos[7:]``, site
        ``eef``).
    table : ArmTable or None
        Joints, ratings, limits and bodies.
    problems, warnings : tuple of str
    """

    path: str
    kind: str
    model: object
    mjcf: str | None
    table: ArmTable | None
    problems: tuple
    warnings: tuple

    @property
    def ok(self) -> bool:
        """True when there is no problem."""
        return not self.problems

    @property
    def n(self) -> int:
        """Number of arm joints (0 without a table)."""
        return self.table.n if self.table is not None else 0

    def write_mjcf(self, out):
        """Write :attr:`mjcf` to ``out`` (``ArmError`` if the import has problems); returns the path."""
        if not self.ok:
            raise ArmError(self.problems)
        out = Path(out)
        out.write_text(self.mjcf)
        return out


def _kind(path):
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return "urdf"
    if suffix in (".xml", ".mjcf"):
        try:
            if ET.parse(str(path)).getroot().tag == "robot":
                return "urdf"
        except ET.ParseError:
            pass
        return "mjcf"
    return None


def _first_line(exc):
    return " ".join(str(exc).split()) or type(exc).__name__


def _finish(path, kind, model, ratings, problems, warnings):
    text = mjcf_text(model, name=Path(path).stem)
    checked = mujoco.MjModel.from_xml_string(text)
    problems = list(problems) + model_problems(checked, path)
    if problems:
        return _fail(path, kind, problems, warnings)
    table = arm_table(checked, Path(path).name, ratings)
    return ArmImport(str(path), kind, checked, text, table, (), tuple(warnings))


def _fail(path, kind, problems, warnings):
    return ArmImport(str(path), kind, None, None, None, tuple(problems), tuple(warnings))


def _read_urdf(path, end_effector):
    robot, root_el, problems = parse_urdf(path)
    if robot is None:
        return _fail(path, "urdf", problems, [])
    plan, more, warnings = plan_chain(robot, str(path), end_effector)
    problems += more
    if problems or plan is None:
        return _fail(path, "urdf", problems, warnings)
    try:
        model = urdf_spec(root_el, plan).compile()
    except Exception as exc:  # mujoco raises ValueError with the compiler's message
        return _fail(path, "urdf", [f"{path}: MuJoCo cannot compile the arm ({_first_line(exc)})."], warnings)
    ratings = {j.name: (j.effort, j.velocity) for j in plan.chain if j.type in HINGE_TYPES}
    return _finish(path, "urdf", model, ratings, [], warnings)


def _last_body(model):
    """The leaf body below the most hinges (then the deepest); ``None`` and the candidates on a tie."""
    kids = {int(model.body_parentid[b]) for b in range(1, model.nbody)}
    leaves = [b for b in range(1, model.nbody) if b not in kids]

    def score(b):
        hinges = depth = 0
        while b > 0:
            hinges += int(
                sum(
                    model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                    for j in range(model.njnt)
                    if model.jnt_bodyid[j] == b
                )
            )
            depth += 1
            b = int(model.body_parentid[b])
        return hinges, depth

    top = max((score(b) for b in leaves), default=None)
    tied = [b for b in leaves if score(b) == top]
    return (tied[0] if len(tied) == 1 else None), [model.body(b).name for b in tied]


def _read_mjcf(path, end_effector):
    warnings: list = []
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    except Exception as exc:
        return _fail(path, "mjcf", [f"{path}: MuJoCo cannot read the MJCF ({_first_line(exc)})."], warnings)
    site = spec.site(EEF_SITE)
    if end_effector is not None:
        body = spec.body(end_effector)
        if body is None or end_effector == "world":
            return _fail(path, "mjcf", [f"{path}: end effector '{end_effector}' is not a body of the file."], warnings)
        if site is not None:
            owner = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.site_bodyid[model.site(EEF_SITE).id])
            if owner != end_effector:
                return _fail(
                    path,
                    "mjcf",
                    [f"{path}: site '{EEF_SITE}' is on body '{owner}', not on the end effector '{end_effector}'."],
                    warnings,
                )
    elif site is None:
        b, tied = _last_body(model)
        if b is None:
            return _fail(
                path,
                "mjcf",
                [f"{path}: the chain ends in several bodies ({', '.join(map(repr, tied))}); name the end effector."],
                warnings,
            )
        end_effector = model.body(b).name
        warnings.append(f"{path}: no site '{EEF_SITE}'; the end effector is the origin of body '{end_effector}'.")
    if site is None:
        spec.body(end_effector).add_site(name=EEF_SITE)
        model = spec.compile()
    return _finish(path, "mjcf", model, None, [], warnings)


def read_arm(path, end_effector=None):
    """Read and check an arm file.

    Parameters
    ----------
    path : str or Path
        A URDF (``.urdf``, or ``.xml`` whose top element is ``<robot>``) or an MJCF.
    end_effector : str or None
        Link (URDF) or body (MJCF) whose origin is the end effector; ``None`` = the MJCF's site
        ``eef``, else the last link of the chain.

    Returns
    -------
    ArmImport
    """
    p = Path(path)
    if not p.is_file():
        return _fail(str(path), "", [f"{path}: the arm file does not exist; give a .urdf or MJCF .xml file."], [])
    kind = _kind(p)
    if kind is None:
        return _fail(
            str(path), "", [f"{path}: unknown arm format '{p.suffix}'; allowed are .urdf and .xml (MJCF)."], []
        )
    return _read_urdf(p, end_effector) if kind == "urdf" else _read_mjcf(p, end_effector)


def load_arm(path, end_effector=None):
    """:func:`read_arm`, raising :class:`ArmError` with every problem if there is any."""
    arm = read_arm(path, end_effector)
    if not arm.ok:
        raise ArmError(arm.problems)
    return arm
