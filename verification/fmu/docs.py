"""The documentation shipped inside each FMU (``documentation/`` of the FMU archive).

``index.html``: what the FMU is, the equations, frames and conventions, the variable table (from
the entry module's metadata, so it cannot drift from the modelDescription), and how to
co-simulate it. ``externalDependencies.txt``: what the host must provide (CPython, numpy,
mujoco) and the ``LD_PRELOAD`` note for hosts that are not Python processes.
"""

from __future__ import annotations

import html
import math
import sys
from pathlib import Path

__all__ = ["index_html", "external_dependencies", "LICENSE_TEXT"]

LICENSE_TEXT = """MIT License

Copyright (c) freeswing developers

Permission is hereby granted, free of charge, to any person obtaining a copy of this software and
associated documentation files (the "Software"), to deal in the Software without restriction,
including without limitation the rights to use, copy, modify, merge, publish, distribute,
sublicense, and/or sell copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in all copies or
substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT
NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND
NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM,
DAMAGES OR OTHER LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT
OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE.
"""

_CSS = """body{font-family:system-ui,sans-serif;max-width:62em;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}code,pre{background:#f4f4f4;padding:0 .2em}pre{padding:.6em;overflow:auto}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:.2em .45em;
vertical-align:top}th{background:#eee}h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.6em}"""

_PLANT_BODY = """
<p>The truth physics of a free-floating space manipulator: {arm}
(MuJoCo, fixed-step RK4, zero gravity, no contacts). Joints can fail
free-swinging; the truth model can differ from the nominal one by mass/inertia scale factors; a
sinusoidal joint-torque disturbance acts on the active joints.</p>
<h2>Equations</h2>
<pre>M(q) nu_dot + c(q, nu) = [0_6 ; tau_j]            (no external wrench on the base)
nu = [v_b (3, inertial), omega_b (3, base frame), theta_dot (n)]
tau_j,i = -passive_damping_i * theta_dot_i               joint i failed (free_swinging and t &gt;= failure_time)
tau_j,i = tau_i + tau_dist,i(t) + tau_ext_i              otherwise
tau_dist,i(t) = dist_bias_i + dist_amplitude_i sin(2 pi dist_frequency_i t + dist_phase_i)</pre>
<p>Torques are held constant over each internal RK4 step of <code>step_size</code> (zero-order
hold); the disturbance is evaluated at the start of each internal step, its time taken from an
integer step counter. A communication step must be a whole number of internal steps.
Invariants of a correct run: total linear and angular momentum constant (zero from rest), system
centre of mass fixed; kinetic energy constant without torque.</p>
<h2>Frames and conventions</h2>
<ul><li>Inertial frame: the world frame of the MJCF; the base starts at its MJCF pose at rest.</li>
<li><code>base_quat</code>: scalar first (w, x, y, z), base-to-inertial rotation.
<code>base_omega</code> in the base body frame (MuJoCo free joint), <code>base_vel</code> inertial.</li>
<li><code>base_att_err</code>: rotation vector of q_b0<sup>-1</sup> &otimes; q_b (q_b0 the initial attitude).</li>
<li>Joint i turns about the local z axis of its body; angles in rad, SI units throughout
(the modelDescription offers deg as display unit).</li>
<li>Momentum about the initial system centre of mass, inertial frame.</li>
<li><code>link_mass_scale[j]</code>, <code>link_inertia_scale[j]</code>: j = 1 the base, j = 2..{b}
{links}.</li></ul>
<h2>Fixed size</h2>
<p>The variable count is fixed when the FMU is built: {n} joints, {b} bodies (the default model
<code>{model}</code>). A <code>model_file</code> with another structure is rejected at
initialisation with a logged reason.</p>
"""

_CTRL_BODY = """
<p>The swing-failure controller of a free-floating manipulator whose joints may fail
free-swinging: it controls the passive (failed) joints and, in task 2, the base attitude through
the dynamic coupling with the active joints. Modes: TSMC (terminal sliding mode), AFTSMC (TSMC
with an adaptive fuzzy disturbance estimate), baseline (computed-torque PD). It knows the arm only
through its own nominal MJCF and the measured inputs.</p>
<h2>Equations</h2>
<pre>y_dd = A theta_dd_A + b,   A = S_y J_c,  J_c = -M_uu^-1 M_ua          (dynamic coupling)
e = y - y_d,  s = e_dot + alpha sig(e)^(P/Q)                       (terminal sliding manifold)
sat(s) = sign(s) for |s| &gt; b, sin(pi s / (2 b)) inside the boundary layer
y_dd_cmd = y_dd_d - alpha (P/Q) max(|e|, e_min)^(P/Q-1) e_dot - eta sat(s) - k s [- d_hat]
theta_dd_A = A+ (y_dd_cmd - b) + (I - A+ A)(-K_n theta_dot_A),  A+ damped near sigma_min(A) = 0
tau_A = M_aa theta_dd_A + M_au nu_dot_u + c_a,  clipped to +-tau_max (clips counted)
AFTSMC: d_hat = theta^T xi(s, s_dot), 7x7 Gaussian sets, 49 rules, theta_dot = gamma s xi (projected)</pre>
<p>Task 1: y = the passive joint angles, constant targets. Task 2: y = [passive joint angle
(quintic from its initial angle to target over <code>move_time</code>), base attitude
2 vec(q_b0<sup>-1</sup> &otimes; q_b)] held at zero.</p>
<h2>Controlled-variable slots</h2>
<p>Arrays indexed j have {j} slots, fixed at build time: task 1 uses one per passive joint
(ascending joint order), task 2 uses j = 1 for the passive joint and j = 2..4 for the base
attitude x, y, z. Unused slots: parameters ignored, outputs 0. Arrays indexed i have {n}
entries (one per joint).</p>
<h2>Timing</h2>
<p>A sampled controller: <code>doStep(t_k, h)</code> samples the inputs, computes the torque and
holds it; after the step the outputs are the torque for [t_k, t_k + h]. The communication step
must equal <code>control_step</code>. Outputs have no direct feedthrough.</p>
"""

_COSIM = """
<h2>How to co-simulate</h2>
<ol><li>Instantiate both FMUs (<code>FreeFloatingManipulator</code>, <code>SwingFailureController</code>)
with logging on (pythonfmu forwards no message at all with loggingOn = false).</li>
<li>Set the parameters in initialisation mode; the Python objects are created at
<code>exitInitializationMode</code>, where invalid parameters are reported: a log message with
status Error, after which every <code>doStep</code> returns fmi2Discard with the same reason
(pythonfmu 0.7.0 cannot return fmi2Error from Python; an exception would be fmi2Fatal, which
makes <code>fmi2FreeInstance</code> crash the process, so these FMUs never raise).</li>
<li>Connect plant <code>q, qd, base_quat, base_omega, base_vel</code> to the controller inputs of
the same names and controller <code>tau</code> to plant <code>tau</code>.</li>
<li>Step at a fixed communication step h (1 ms by default): controller first, then the plant
(Gauss-Seidel). The plant then integrates [t_k, t_k+h] with the torque computed from the
measurements at t_k. A Jacobi master (e.g. libcosim) gives the plant the torque of the previous
step: one communication step of delay.</li>
<li>Check every status: <code>fmi2Discard</code> from <code>doStep</code> means the step was not
taken (non-finite input, wrong step size, numerical trouble); the reason is in the log.</li></ol>
<p>The freeswing distribution ships a master (<code>freeswing simulate SCENARIO.toml</code>) and an
SSP file (<code>freeswing.ssp</code>) with both FMUs, their connections and the study's parameter set.
A reference result in the FMI cross-check format is in <code>extra/reference/</code>.</p>
"""


def _var_table(variables: list) -> str:
    rows = []
    for r in variables:
        rng = ""
        if r["type"] in ("Real", "Integer"):
            lo, hi = r["min"], r["max"]
            fmt = lambda v: "" if v is None or (isinstance(v, float) and math.isinf(v)) else f"{v:g}"  # noqa: E731
            if lo == math.ulp(0.0):  # the smallest positive double: "> 0"
                rng = f"(0, {fmt(hi)}]"
            elif fmt(lo) or fmt(hi):
                rng = f"[{fmt(lo)}, {fmt(hi)}]"
        start = (
            "" if r["start"] is None else (f"{r['start']:.6g}" if isinstance(r["start"], float) else str(r["start"]))
        )
        rows.append(
            "<tr>"
            + "".join(
                f"<td>{html.escape(str(x))}</td>"
                for x in (
                    r["vr"],
                    r["name"],
                    r["type"],
                    r["causality"],
                    r["variability"],
                    r["initial"] or "",
                    r.get("unit") or "",
                    rng,
                    start,
                    r["description"],
                )
            )
            + "</tr>"
        )
    head = "".join(
        f"<th>{h}</th>"
        for h in ("vr", "name", "type", "causality", "variability", "initial", "unit", "range", "start", "description")
    )
    return f"<table><tr>{head}</tr>\n" + "\n".join(rows) + "</table>"


def mjcf_table(path) -> str:
    """HTML table of the bodies of an MJCF: joint, offset, rotation, mass, COM, inertia."""
    import xml.etree.ElementTree as ET

    rows = []

    def walk(body, parent):
        j = body.find("joint")
        fj = body.find("freejoint")
        inert = body.find("inertial")
        rows.append(
            (
                body.get("name", "?"),
                parent,
                "free" if fj is not None else (j.get("name", "") if j is not None else ""),
                body.get("pos", "0 0 0"),
                body.get("quat", "1 0 0 0"),
                inert.get("mass", "") if inert is not None else "",
                inert.get("pos", "") if inert is not None else "",
                inert.get("diaginertia", "") if inert is not None else "",
            )
        )
        for child in body.findall("body"):
            walk(child, body.get("name", "?"))

    root = ET.parse(str(path)).getroot()
    worldbody = root.find("worldbody")
    assert worldbody is not None  # the bundled MJCF has one
    for b in worldbody.findall("body"):
        walk(b, "world")
    head = "".join(
        f"<th>{h}</th>"
        for h in (
            "body",
            "parent",
            "joint",
            "pos in parent (m)",
            "quat in parent (w x y z)",
            "mass (kg)",
            "COM in body (m)",
            "principal inertia (kg.m2)",
        )
    )
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape(x)}</td>" for x in r) + "</tr>" for r in rows)
    return (
        f"<h2>Default model parameters</h2><p>From the bundled <code>{html.escape(Path(path).name)}</code>: each "
        f"joint turns about the local z axis of its body; the end effector is the site "
        f"<code>eef</code> of the last link.</p><table><tr>{head}</tr>\n{body}</table>"
    )


#: the plant page's arm for the bundled ssrms7.xml (``index_html(arm=...)`` for another arm)
_SSRMS = {
    "arm": "an SSRMS-type 7-DOF arm on a 1000&nbsp;kg spacecraft base",
    "links": "link1..link7",
    "model": "ssrms7.xml",
}


def index_html(kind: str, variables: list, info: dict, version: str, mjcf=None, arm=None) -> str:
    """The FMU's ``documentation/index.html``.

    Parameters
    ----------
    kind : {"plant", "controller"}
    variables, info : list, dict
        The entry module's ``variables()`` and ``model_info()``.
    version : str
        Package version.
    mjcf : path, optional
        The bundled default MJCF (its body table is printed).
    arm : dict, optional
        The plant page's ``arm`` (in words, HTML), ``links`` (the bodies after the base) and
        ``model`` (file name) of another arm; None = the SSRMS's.
    """
    if kind == "plant":
        body = _PLANT_BODY.replace("{n}", str(info["n_joints"])).replace("{b}", str(info["n_bodies"]))
        for key, value in (arm or _SSRMS).items():
            body = body.replace("{" + key + "}", value)
    else:
        body = _CTRL_BODY.replace("{n}", str(info["n_joints"])).replace("{j}", str(info["j_max"]))
    name = html.escape(info["modelName"])
    return (
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{name}</title>"
        f"<style>{_CSS}</style></head><body><h1>{name} {html.escape(version)}</h1>"
        f"<p><em>{html.escape(info['description'])}</em></p>{body}"
        f"{mjcf_table(mjcf) if mjcf else ''}{_COSIM}"
        f"<h2>Variables</h2>{_var_table(variables)}"
        f"<h2>Licence</h2><p>MIT (see <code>licenses/LICENSE.txt</code>). Part of freeswing "
        f"{html.escape(version)}.</p></body></html>\n"
    )


_CONTROLLER_DEPS = "* scipy (>= 1.11) and python-control (>= 0.10) (baseline LQR design)."


def _numba_note(pkg: str, what: str) -> str:
    return f"""* numba (>= 0.61): {what} is compiled
  (resources/{pkg}/kernel.py). The FMU carries numba's cache of it
  (resources/{pkg}/__pycache__/*.nbi, *.nbc, and *.deps.nbd: the hash of the modules the kernel
  calls, so a changed dependency recompiles it), valid for the numba version and the CPU of
  the build machine; elsewhere the kernel is compiled at the first step of the first instance
  in a process (seconds) and cached next to the extracted source when that folder is writable."""


def external_dependencies(kind: str) -> str:
    """The FMU's ``documentation/externalDependencies.txt``."""
    pkg = "plant" if kind == "plant" else "controller_fmu"
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    compiled = (
        "the torque and output arithmetic around MuJoCo's step"
        if kind == "plant"
        else "the control law after M(q), c(q, nu)"
    )
    extra = "" if kind == "plant" else chr(10) + _CONTROLLER_DEPS
    return f"""External dependencies of this FMU
==================================

This FMU is a pythonfmu 0.7.0 FMU: its shared library embeds no Python. It runs the Python code
in resources/ ({pkg}/ and its entry module) in the CPython interpreter of the host process and
needs, installed in that interpreter:

* CPython 3.11 or newer (built with {py}); the library is linked against the CPython C API
  but not against a particular libpython file;
* numpy (>= 1.26);
* mujoco (>= 3.10, < 5), the MuJoCo physics engine and its Python bindings
  {"(plant dynamics)" if kind == "plant" else "(nominal model of the controller)"};
{_numba_note(pkg, compiled)}{extra}

Hosts that are Python processes (fmpy, libcosimpy, the freeswing master) provide the interpreter
already. A host that is not a Python process on Linux must load libpython into the process before
it loads this FMU, e.g.

    LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0 some-fmi-tool ...

(use the libpython3.x.so of the interpreter whose site-packages hold numpy, mujoco and numba; set
PYTHONHOME / PYTHONPATH if that interpreter is not the default one). On Windows the python3x.dll
of that interpreter must be on the DLL search path.

All FMUs of one process share that interpreter and its sys.modules: this FMU's entry module has
a unique name (freeswing_{"plant" if kind == "plant" else "controller"}); its package is imported as "{pkg}"
(an already imported "{pkg}" module of the host is used as is).
"""
