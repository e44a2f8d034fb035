"""The inputs of a build for another arm: ``freeswing build --model ARM.xml|ARM.urdf`` (docs/arms.md).

:func:`arm_build` reads and checks the arm (:func:`verification.arm.load_arm`; a URDF converted as
docs/arms.md says) and returns an :class:`ArmBuild`: the files the build stages into both FMU
packages (the arm's full-precision MJCF in ``models/`` and the manifest ``models/default.json``
that makes it the package's default model, read by ``_vendor/arm.py``), the bytes that enter the
build's content hash, the SSP's scenario and the documentation page (joint table and home-pose
drawing).

The arm's drives and ratings come from its ``[arm]`` table beside the model
(:mod:`verification.arm.drives`; without one: the file's ratings, stated defaults and a warning,
printed by the build and kept in the manifest's ``drives.warnings`` and on the documentation
page). They enter the manifest as ``drives`` (per joint), from which both FMUs take their
defaults (the plant's ``armature`` and ``gear_ratio``, the ratings its hardware profiles' friction
refers to; the controller's ``joint_rate_limit``, ``tau_max``, ``observer_rate_limit``,
``observer_startup_rate_limit`` and ``armature``).

The home pose is the model's own (``qpos0``: the MJCF's hinge ``ref``, zeros for a URDF). The SSP's
scenario is the paper's task 1 on that arm: the failed joints of
:func:`controller_fmu._vendor.arm.default_passive` (n - 3 and n - 1, or n - 1 below 6 joints), each to its home
angle + 20 deg, AFTSMC in the flight configuration (eta = 0.3, the observer at its flight gain),
30 s at 1 kHz, the arm on its drives (the ``[arm]`` table's armature and gear ratio), ideal
sensing, no model error or disturbance (per-arm requirements are not built yet).
"""

from __future__ import annotations

import html
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from controller_fmu._vendor.arm import BUILD_MANIFEST, default_passive, j_max

from ..arm.drives import TABLE_SUFFIX, ArmDrives
from ..errors import FreeswingInputError
from ..scenario import Scenario

__all__ = ["ArmBuild", "arm_build", "TARGET_OFFSET_DEG"]

#: the SSP scenario's target: each failed joint's home angle + this, deg (the paper's +20 deg)
TARGET_OFFSET_DEG = 20.0
_RESERVED = ("ssrms7", "ssrms7_station")  # the bundled models' names


@dataclass(frozen=True)
class ArmBuild:
    """One arm, ready to be built into both FMUs.

    Attributes
    ----------
    source : str
        The file read.
    model_file : str
        File name of the arm's MJCF in each package's ``models/``.
    mjcf : str
        The MJCF text (full precision; ``verification.arm.writer``).
    q0_deg : tuple of float, shape (n,)
        Home joint angles, deg.
    description : str
        The arm in words (the FMUs' descriptions).
    n, n_bodies, j_max : int
        Joints, bodies incl. the base, controlled-variable slots.
    table_md : str
        The joint and body tables (markdown).
    table_html : str
        The same as HTML tables.
    bodies : tuple of verification.arm.table.BodyRow
        The bodies, base first.
    model : mujoco.MjModel
        The compiled arm (for the drawing).
    drives : verification.arm.drives.ArmDrives
        Gear ratio, armature, torque rating and rate limit per joint, their sources and warnings.
    joint_names : tuple of str
        The hinges in joint order.
    """

    source: str
    model_file: str
    mjcf: str
    q0_deg: tuple
    description: str
    n: int
    n_bodies: int
    j_max: int
    table_md: str
    table_html: str
    bodies: tuple
    model: object
    drives: ArmDrives
    joint_names: tuple

    @property
    def table_file(self) -> str:
        """File name of the resolved ``[arm]`` table written beside :attr:`model_file` in the build's
        output (every value explicit, so a scenario naming that MJCF gets the same drives)."""
        return Path(self.model_file).stem + TABLE_SUFFIX

    @property
    def warnings(self) -> tuple:
        """The drives' warnings (no ``[arm]`` table, defaulted fields), one line each."""
        return tuple(self.drives.warnings)

    def package_files(self) -> dict:
        """Path relative to the package (``models/...``) -> text, staged into both FMU packages."""
        manifest = {
            "model": self.model_file,
            "q0_deg": list(self.q0_deg),
            "description": self.description,
            "drives": self.drives.as_dict(),
        }
        return {f"models/{self.model_file}": self.mjcf, f"models/{BUILD_MANIFEST}": json.dumps(manifest, indent=1)}

    def hash_bytes(self) -> bytes:
        """What of the arm shapes the build (a content-hash input)."""
        return json.dumps(self.package_files(), sort_keys=True).encode()

    def scenario(self) -> Scenario:
        """The SSP's parameter set (module docstring), with the controller defaults of the arm's
        drives written out."""
        q0 = tuple(math.radians(a) for a in self.q0_deg)
        failed = default_passive(self.n)
        return Scenario(
            task=1,
            controller="AFTSMC",
            name=f"{Path(self.model_file).stem}-task1-aftsmc",
            duration=30.0,
            q0=q0,
            qd0=(0.0,) * self.n,
            failed_joints=failed,
            target=tuple(q0[j - 1] + math.radians(TARGET_OFFSET_DEG) for j in failed),
            armature=tuple(self.drives.armature_kgm2),
            gear_ratio=tuple(self.drives.gear_ratio),
            params=(("eta", 0.3), ("observer_gain", _flight_gain()), *self._controller_params()),
        )

    def _controller_params(self) -> tuple:
        """The controller defaults the arm's drives set (``joint_rate_limit``, ``tau_max``,
        ``observer_rate_limit``, ``observer_startup_rate_limit``:
        :func:`controller_fmu.flight.arm_controller_defaults`), written into
        the scenario so that an in-process run of it is the FMUs' run (their defaults are the same)."""
        from controller_fmu.flight import arm_controller_defaults

        c = arm_controller_defaults(self.drives.as_dict())
        return tuple(sorted((k, v) for k, v in c.items() if k != "armature"))

    def doc_terms(self) -> dict:
        """The plant documentation page's terms for this arm (:func:`verification.fmu.docs.index_html`)."""
        names = [b.name for b in self.bodies]
        return {
            "arm": html.escape(f"a {self.description}"),
            "links": html.escape(f"{names[1]}..{names[-1]}"),
            "model": html.escape(self.model_file),
        }

    def page(self, built, png: str) -> str:
        """The documentation page: what was built (file names), the drawing (``png``, beside it) and
        the joint table."""
        rows = "".join(f"<li><code>{html.escape(n)}</code></li>" for n in built)
        sc = self.scenario()
        return (
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(self.model_file)}</title></head><body>"
            f"<h1>freeswing FMUs for {html.escape(Path(self.source).name)}</h1>"
            f"<p>{html.escape(self.description)}: n = {self.n} joints (<code>q[1..{self.n}]</code>, "
            f"<code>tau[1..{self.n}]</code>), {self.n_bodies} bodies incl. the base (per-body scales "
            f"<code>link_mass_scale[1..{self.n_bodies}]</code>), J_MAX = {self.j_max} controlled-variable "
            f"slots. Both FMUs carry <code>models/{html.escape(self.model_file)}</code> as their default "
            "model (truth and nominal).</p>"
            f"<p>Built:</p><ul>{rows}</ul>"
            f"<p>The SSP's case: task 1, joints {', '.join(map(str, sc.failed_joints))} failed, each to its "
            f"home angle + {TARGET_OFFSET_DEG:g} deg, AFTSMC, {sc.duration:g} s.</p>"
            f"<h2>Home pose</h2><p><img src='{html.escape(png)}' alt='the arm at its home pose'></p>"
            f"<h2>Joints and bodies</h2>{self.table_html}"
            f"<h2>Drives and ratings</h2><p>{html.escape(self._drives_source())}</p>"
            f"{_html_tables(self.drives.to_markdown(self.joint_names))}"
            + "".join(f"<p><strong>Warning:</strong> {html.escape(w)}</p>" for w in self.warnings)
            + "</body></html>\n"
        )

    def _drives_source(self) -> str:
        where = f"the [arm] table {Path(self.drives.table).name}" if self.drives.table else "no [arm] table"
        return (
            f"From {where}; a rating the table does not give is the arm file's (URDF limit effort and "
            "velocity, MJCF actuatorfrcrange), else the stated default (docs/arms.md). The controller's "
            "defaults: joint_rate_limit the smallest rate limit, tau_max 1e4/2332 x the rating, "
            "armature the table's."
        )


def _flight_gain() -> float:
    from controller_fmu.observer import FLIGHT_GAIN

    return float(FLIGHT_GAIN)


def _model_file(stem: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", stem) or "arm"
    return f"{'user_' if name in _RESERVED else ''}{name}.xml"


def _html_tables(md: str) -> str:
    """Markdown pipe tables (and paragraphs) of :meth:`ArmTable.to_markdown` as HTML."""
    out: list[str] = []
    rows: list[list[str]] = []

    def flush():
        if rows:
            head, body = rows[0], rows[2:]
            out.append(
                "<table><tr>"
                + "".join(f"<th>{html.escape(c)}</th>" for c in head)
                + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body)
                + "</table>"
            )
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        else:
            flush()
            if line.strip():
                out.append(f"<p>{html.escape(line)}</p>")
    flush()
    return "\n".join(out)


def arm_build(path, end_effector=None, table=None) -> ArmBuild:
    """Read and check an arm file for a build.

    Parameters
    ----------
    path : str or Path
        A URDF or an MJCF (docs/arms.md).
    end_effector : str or None
        Link (URDF) or body (MJCF) of the end effector (None: the site ``eef``, else the chain's end).
    table : str or Path or None
        The ``[arm]`` table (None: ``ARM.arm.toml`` beside the arm, if there is one).

    Returns
    -------
    ArmBuild

    Raises
    ------
    FreeswingInputError
        The arm's and its ``[arm]`` table's problems, in one line (each names the file and the
        element or field).
    """
    from ..arm import read_arm
    from ..arm.drives import arm_drives

    arm = read_arm(path, end_effector)
    if not arm.ok:
        raise FreeswingInputError(" ".join(arm.problems))
    names = tuple(j.name for j in arm.table.joints)
    drives, problems = arm_drives(arm, table)
    if problems:
        raise FreeswingInputError(" ".join(problems))
    m = arm.model
    n, n_bodies = arm.n, m.nbody - 1
    base = arm.table.bodies[0]
    description = f"{n}-DOF arm '{Path(path).stem}' on a {base.mass:.6g} kg base '{base.name}'"
    md = arm.table.to_markdown()
    return ArmBuild(
        source=str(path),
        model_file=_model_file(Path(path).stem),
        mjcf=arm.mjcf,
        q0_deg=tuple(math.degrees(float(x)) for x in m.qpos0[7:]),
        description=description,
        n=n,
        n_bodies=n_bodies,
        j_max=j_max(n),
        table_md=md,
        table_html=_html_tables(md),
        bodies=tuple(arm.table.bodies),
        model=m,
        drives=drives,
        joint_names=names,
    )
