"""The lumped effect delta of the bound analysis, against independent measurements.

* along a closed-loop TSMC run, ``delta`` from the truth/nominal models must equal what the
  recorded sliding variables show: ``(s[k+1] - s[k])/h + eta sat(s[k]) + k s[k]`` (the deviation of
  the realised s_dot from the reaching law);
* the static disturbance gain of :func:`design_analysis` must equal the passive-joint (and base)
  acceleration the plant itself produces from rest under a torque on one joint.
"""

import math

import numpy as np
import pytest

from controller_fmu.flight import PAPER_LAW
from verification import study as C
from verification.cosim.inprocess import run_inprocess


def _sat(s, b):
    return np.sin(0.5 * np.pi * np.clip(s / b, -1.0, 1.0))


@pytest.mark.parametrize("task,eta", [(1, 1.5), (1, 0.1), (2, 1.0)])
def test_delta_matches_the_sliding_variables(task, eta):
    # the paper's law (the flight features off): s follows the reaching law plus delta
    params = {"eta": eta, "observer_gain": 0.0, **PAPER_LAW}
    sc = C.study_scenario(task).replace(controller="TSMC", duration=0.6, params=params)
    tr = run_inprocess(sc)
    assert tr.meta["status"] == "ok"
    d = C.lumped_delta(tr, sc, stride=1)
    p = sc.param_dict()
    h = sc.comm_step
    s = tr["s"]
    fd = (s[1:] - s[:-1]) / h + p["eta"] * _sat(s[:-1], p["b"]) + p["k"] * s[:-1]
    ref = 0.5 * (d["delta"][1:] + d["delta"][:-1])  # the difference quotient is a midpoint value
    sel = tr.t[:-1] >= 0.05  # past the first-step transient of s_dot
    scale = np.max(np.abs(ref[sel]), axis=0)  # per controlled variable
    assert np.all(np.max(np.abs(fd[sel] - ref[sel]), axis=0) <= 0.03 * scale + 5e-4)
    # and it is not trivially zero: the study's uncertainty and disturbance are felt
    assert np.max(np.abs(d["delta"][:, 0])) > 0.01
    # the disturbance part is exactly linear in the disturbance amplitude
    sc2 = sc.replace(dist_amplitude=tuple(2.0 * np.asarray(sc.dist_amplitude)))
    d2 = C.lumped_delta(tr, sc2, stride=50)
    np.testing.assert_allclose(d2["delta_dist"], 2.0 * d["delta_dist"][::50], rtol=1e-9, atol=1e-12)


def test_delta_is_zero_for_an_exact_model():
    sc = C.study_scenario(1).replace(
        controller="TSMC",
        duration=0.2,
        link_mass_pct=0.0,
        link_inertia_pct=0.0,
        dist_amplitude=0.0,
        params={"observer_gain": 0.0, **PAPER_LAW},
    )
    tr = run_inprocess(sc)
    d = C.lumped_delta(tr, sc, stride=1)
    assert np.max(np.abs(d["delta"])) < 1e-8
    # while the uncertain model is not
    sc_u = sc.replace(
        link_mass_pct=C.study_scenario(1).link_mass_pct, link_inertia_pct=C.study_scenario(1).link_inertia_pct
    )
    assert np.max(np.abs(C.lumped_delta(tr, sc_u, stride=1)["delta"])) > 1e-2


@pytest.mark.parametrize("task", [1, 2])
def test_design_gain_matches_the_plant(task):
    from plant import FreeFloatingPlant, PlantConfig, describe_model

    sc = C.study_scenario(task)
    dz = C.design_analysis(sc, etas=(0.1, 1.5))
    G = np.asarray(dz["gain"])
    info = describe_model(None)
    h = 1e-3
    for j in [i for i in range(sc.n) if i not in set(sc.passive_index.tolist())]:
        kw = sc.plant_kwargs(len(info.body_names))
        kw.update(dist_amplitude=(0.0,) * sc.n)
        plant = FreeFloatingPlant(PlantConfig(**kw))
        tau = np.zeros(sc.n)
        tau[j] = 1.0
        plant.do_step(tau, h)
        y = plant.outputs()
        acc = [y["qd"][i] / h for i in sc.passive_index]
        if task == 2:
            acc += list(y["base_omega"] / h)
        # from rest the velocity-dependent terms are O(h): the difference quotient is the acceleration
        np.testing.assert_allclose(acc, G[:, j], rtol=2e-3, atol=1e-7)
    # the envelope over one period is the amplitude-weighted gain when all phases are equal
    amp = np.asarray(dz["amplitude_Nm"])
    np.testing.assert_allclose(dz["dist_envelope"], np.abs(G @ amp), rtol=1e-4)
    assert dz["model_t0"][1.5][0] > dz["model_t0"][0.1][0] or task == 2


@pytest.mark.parametrize("task,eta_lo,eta_hi", [(1, 0.1, 1.5), (2, 0.05, 1.0)])
def test_study_disturbance_follows_the_design_rule(task, eta_lo, eta_hi):
    """The rule of the scenario files: the same open-loop acceleration a_d on every active joint
    (A_i = a_d I_eff,i, amplitudes rounded to 0.1 N.m), with a_d placing the disturbance part of
    delta on the task's most sensitive controlled variable near sqrt(eta_lo eta_hi)."""
    sc = C.study_scenario(task)
    dz = C.design_analysis(sc, etas=(0.1,))
    act = [i for i in range(sc.n) if i not in set(sc.passive_index.tolist())]
    a_d = np.asarray(dz["a_d"])[act]
    amp = np.asarray(dz["amplitude_Nm"])[act]
    big = amp >= 1.0  # rounding to 0.1 N.m dominates below
    assert np.ptp(a_d[big]) / a_d[big].mean() < 0.03
    top = max(dz["dist_envelope"])
    assert eta_lo < top < eta_hi
    assert top == pytest.approx(math.sqrt(eta_lo * eta_hi), rel=0.05)
    # the disturbance on a joint is a small part of the SSRMS joint rating (2332 N.m)
    assert amp.max() < 0.1 * 2332.0
