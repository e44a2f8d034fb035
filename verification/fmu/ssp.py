"""The SSP system file ``freeswing.ssp``: plant + controller, connections, the study's parameters.

Layout of the archive (SSP 1.0)::

    SystemStructure.ssd                     the system
    resources/FreeFloatingManipulator.fmu   component "plant"
    resources/SwingFailureController.fmu    component "controller"

``SystemStructure.ssd`` declares both components with every input and output as a connector,
the 38 scalar connections (plant ``q, qd, base_quat, base_omega, base_vel`` -> controller inputs of the
same names, controller ``tau`` -> plant ``tau``, plant ``failed`` -> controller ``free_swinging``: the
failure detection, Booleans), one inline parameter set per component (the
complete scenario: every parameter of the scenario is bound, so a master that reads only the SSP
runs the study's case whatever the FMU defaults are), units, and a DefaultExperiment with the
scenario's duration and, as an OSP annotation, the fixed communication step (libcosim reads it).

Written with the ``ssd``/``ssc``/``ssv`` namespace prefixes of the standard (libcosim's parser
matches the prefixes literally); validated against the SSP 1.0 schema shipped with fmpy.

For OMSimulator the system carries a vendor annotation (``org.openmodelica``: the fixed-step
master ``oms-ma`` at the communication step): its SSP importer cannot add a system without it.
OMSimulator reads only the first ``ssc:Annotation`` of a system, so it is the only one there.
String parameters bound to the empty string (``model_file = ""``: the bundled model) are left
out of the parameter set and the connectors (the FMU's own default is the same; OMSimulator
drops empty String bindings with errors).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from xml.dom import minidom

from controller_fmu.observer import FLIGHT_GAIN

from ..atomic import atomic_path
from ..scenario import ARM_PRESETS, BUNDLED_SCENARIO_DIR, Scenario, load_scenario
from .model_description import UNITS
from .params import controller_parameters, plant_parameters
from .ssd import NAMESPACES, SSD_NAME

__all__ = [
    "default_scenario",
    "scenario_source",
    "write_ssp",
    "ssd_text",
    "bound_parameters",
    "CONNECTIONS",
    "SSD_NAME",
    "PLANT_ELEMENT",
    "CONTROLLER_ELEMENT",
    "OMS_ANNOTATION",
    "OSP_ANNOTATION",
]

PLANT_ELEMENT = "plant"
CONTROLLER_ELEMENT = "controller"
#: vendor annotation types written into the SSD
OMS_ANNOTATION = "org.openmodelica"
OSP_ANNOTATION = "com.opensimulationplatform"
#: (from element, base name, to element, base name) of each connected array
CONNECTIONS = (
    (PLANT_ELEMENT, "q", CONTROLLER_ELEMENT, "q"),
    (PLANT_ELEMENT, "qd", CONTROLLER_ELEMENT, "qd"),
    (PLANT_ELEMENT, "base_quat", CONTROLLER_ELEMENT, "base_quat"),
    (PLANT_ELEMENT, "base_omega", CONTROLLER_ELEMENT, "base_omega"),
    (PLANT_ELEMENT, "base_vel", CONTROLLER_ELEMENT, "base_vel"),
    (CONTROLLER_ELEMENT, "tau", PLANT_ELEMENT, "tau"),
    (PLANT_ELEMENT, "failed", CONTROLLER_ELEMENT, "free_swinging"),
)
_STUDY_CANDIDATES = ("study_task1_aftsmc", "study_task1")
#: the flight configuration the requirements verify: AFTSMC at eta = 0.3 (the paper's run 13) with the
#: momentum observer at its flight gain (the controller FMU's defaults, written out in the set)
_FLIGHT_PARAMS = (("eta", 0.3), ("observer_gain", FLIGHT_GAIN))


def default_scenario() -> Scenario:
    """The SSP's case: the paper's task 1 flown with the flight configuration on the flight arm.

    The plant carries the flight arm's drives (``[arm] preset = "flight"``: armature and gear ratio
    of every joint) and the "nominal" hardware profile; the controller is at its defaults (the
    flight configuration, :mod:`controller_fmu.flight`) with the scenario's own parameters.

    The study's task-1 scenario file (``verification/study/scenarios/study_task1*.toml``) when it
    exists, with ``controller = "AFTSMC"``, eta = 0.3 and the observer at its flight gain (if the
    file was written for another controller); otherwise a built-in equivalent: joints 4 and 6
    failed, targets theta0 + 20 deg, truth masses and inertias +20 %, a 5 N.m 0.2 Hz disturbance on
    every active joint, 30 s at 1 kHz, the same controller (docs/design.md, docs/fmi.md §7.3).
    """
    for stem in _STUDY_CANDIDATES:
        p = BUNDLED_SCENARIO_DIR / f"{stem}.toml"
        if p.is_file():
            sc = load_scenario(p)
            if sc.task == 1:
                if sc.controller != "AFTSMC":
                    sc = sc.replace(controller="AFTSMC", params=dict(_FLIGHT_PARAMS))
                sc = sc.replace(name=f"{sc.name}-aftsmc" if "aftsmc" not in sc.name.lower() else sc.name)
                return _on_flight_hardware(sc)
    return _on_flight_hardware(
        Scenario(
            task=1,
            controller="AFTSMC",
            name="task1-aftsmc",
            duration=30.0,
            failed_joints=(4, 6),
            target=(math.radians(-40.0), math.radians(50.0)),
            link_mass_pct=20.0,
            link_inertia_pct=20.0,
            dist_amplitude=5.0,
            dist_frequency=0.2,
            params=_FLIGHT_PARAMS,
        )
    )


def _on_flight_hardware(sc: Scenario) -> Scenario:
    """The scenario on the flight arm with the plant at the "nominal" hardware profile."""
    armature, gear_ratio = ARM_PRESETS["flight"]
    return sc.replace(armature=armature, gear_ratio=gear_ratio, hardware=(("hardware_profile", "nominal"),))


def scenario_source(scenario: Scenario) -> bytes:
    """Canonical bytes of a scenario (a content-hash input)."""
    return json.dumps(scenario.to_dict(), sort_keys=True).encode()


def bound_parameters(params: dict, md) -> dict:
    """The parameters an SSP binds: ``params`` without String values that are empty.

    Parameters
    ----------
    params : dict
        {variable name: value} of one component (from :mod:`verification.fmu.params`).
    md : fmpy ModelDescription
        The component's model description (gives each variable's type).

    Returns
    -------
    dict
        The same mapping, in the same order, without the empty String bindings.
    """
    types = {v.name: v.type for v in md.modelVariables}
    return {k: v for k, v in params.items() if not (types.get(k) == "String" and str(v) == "")}


def _q(prefix: str, tag: str) -> str:
    return f"{prefix}:{tag}"


def _ssc_type(v) -> tuple:
    if v.type == "Real":
        return "Real", ({"unit": v.unit} if v.unit else {})
    return v.type, {}


def _component(parent, name: str, source: str, md, params: dict, set_name: str, units: set):
    comp = ET.SubElement(
        parent, _q("ssd", "Component"), {"name": name, "type": "application/x-fmu-sharedlibrary", "source": source}
    )
    conns = ET.SubElement(comp, _q("ssd", "Connectors"))
    by_name = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        if v.causality in ("input", "output") or v.name in params:
            kind = "parameter" if v.causality == "parameter" else v.causality
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": v.name, "kind": kind})
            typ, attrs = _ssc_type(v)
            if "unit" in attrs:
                units.add(attrs["unit"])
            ET.SubElement(c, _q("ssc", typ), attrs)
    pbs = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
    pb = ET.SubElement(pbs, _q("ssd", "ParameterBinding"))
    pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
    ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), {"version": "1.0", "name": set_name})
    plist = ET.SubElement(ps, _q("ssv", "Parameters"))
    for pname, value in params.items():
        v = by_name[pname]
        p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": pname})
        if v.type == "Real":
            ET.SubElement(p, _q("ssv", "Real"), {"value": repr(float(value))})
        elif v.type == "Integer":
            ET.SubElement(p, _q("ssv", "Integer"), {"value": str(int(value))})
        elif v.type == "Boolean":
            ET.SubElement(p, _q("ssv", "Boolean"), {"value": "true" if value else "false"})
        else:
            ET.SubElement(p, _q("ssv", "String"), {"value": str(value)})
    return comp


def _oms_master(system, step: float) -> None:
    """OMSimulator's system annotation: a weakly coupled system, fixed-step master at ``step`` s."""
    sa = ET.SubElement(system, _q("ssd", "Annotations"))
    a = ET.SubElement(sa, _q("ssc", "Annotation"), {"type": OMS_ANNOTATION})
    oa = ET.SubElement(a, _q("oms", "Annotations"))
    si = ET.SubElement(oa, _q("oms", "SimulationInformation"))
    ET.SubElement(
        si,
        _q("oms", "FixedStepMaster"),
        {
            "description": "oms-ma",
            "stepSize": repr(float(step)),
            "absoluteTolerance": "0.0001",
            "relativeTolerance": "0.0001",
        },
    )


def ssd_text(plant_md, controller_md, scenario: Scenario, *, plant_source: str, controller_source: str) -> bytes:
    """The SystemStructure.ssd document (UTF-8 bytes)."""
    root = ET.Element(
        _q("ssd", "SystemStructureDescription"),
        {
            "xmlns:ssd": NAMESPACES["ssd"],
            "xmlns:ssc": NAMESPACES["ssc"],
            "xmlns:ssv": NAMESPACES["ssv"],
            "xmlns:osp": NAMESPACES["osp"],
            "xmlns:oms": NAMESPACES["oms"],
            "version": "1.0",
            "name": "freeswing",
            "generationTool": "freeswing",
        },
    )
    system = ET.SubElement(
        root,
        _q("ssd", "System"),
        {
            "name": "freeswing",
            "description": (
                f"free-floating manipulator plant + swing-failure controller; parameter set "
                f"{scenario.name!r} (task {scenario.task}, {scenario.controller})"
            ),
        },
    )
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units: set[str] = set()
    set_name = scenario.name
    _component(
        elements,
        PLANT_ELEMENT,
        plant_source,
        plant_md,
        bound_parameters(plant_parameters(scenario, plant_md), plant_md),
        set_name,
        units,
    )
    _component(
        elements,
        CONTROLLER_ELEMENT,
        controller_source,
        controller_md,
        bound_parameters(controller_parameters(scenario, controller_md), controller_md),
        set_name,
        units,
    )
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    mds = {PLANT_ELEMENT: plant_md, CONTROLLER_ELEMENT: controller_md}
    for a, base_a, b, base_b in CONNECTIONS:
        names_a = [v.name for v in mds[a].modelVariables if v.name.partition("[")[0] == base_a]
        names_b = {v.name for v in mds[b].modelVariables if v.name.partition("[")[0] == base_b}
        for na in names_a:
            nb = base_b + na[len(base_a) :]
            if nb not in names_b:
                raise ValueError(f"SSP: {b}.{nb} missing for the connection from {a}.{na}")
            ET.SubElement(
                conns,
                _q("ssd", "Connection"),
                {"startElement": a, "startConnector": na, "endElement": b, "endConnector": nb},
            )
    _oms_master(system, scenario.comm_step)
    ue = ET.SubElement(root, _q("ssd", "Units"))
    for u in sorted(units, key=lambda x: list(UNITS).index(x)):
        exps = UNITS[u][0]
        un = ET.SubElement(ue, _q("ssc", "Unit"), {"name": u})
        ET.SubElement(un, _q("ssc", "BaseUnit"), {k: str(v) for k, v in exps.items()})
    de = ET.SubElement(
        root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(float(scenario.duration))}
    )
    ann = ET.SubElement(de, _q("ssd", "Annotations"))
    an = ET.SubElement(ann, _q("ssc", "Annotation"), {"type": OSP_ANNOTATION})
    alg = ET.SubElement(an, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(float(scenario.comm_step))})
    raw = ET.tostring(root, encoding="unicode")
    return minidom.parseString(raw).toprettyxml(indent="  ", encoding="UTF-8")


def write_ssp(path, plant_fmu, controller_fmu, scenario: Scenario | None = None) -> Path:
    """Write ``freeswing.ssp`` (a zip with SystemStructure.ssd and both FMUs in resources/).

    Parameters
    ----------
    path : path
        Output file.
    plant_fmu, controller_fmu : path
        The built FMUs (copied into the archive).
    scenario : Scenario, optional
        The parameter set (default :func:`default_scenario`).
    """
    from fmpy import read_model_description

    sc = scenario if scenario is not None else default_scenario()
    plant_fmu, controller_fmu = Path(plant_fmu), Path(controller_fmu)
    pmd = read_model_description(str(plant_fmu))
    cmd = read_model_description(str(controller_fmu))
    ps, cs = f"resources/{plant_fmu.name}", f"resources/{controller_fmu.name}"
    text = ssd_text(pmd, cmd, sc, plant_source=ps, controller_source=cs)
    path = Path(path)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, text)
        z.write(plant_fmu, ps)
        z.write(controller_fmu, cs)
    return path
