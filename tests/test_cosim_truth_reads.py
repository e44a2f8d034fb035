"""The fmpy master reads the plant's truth outputs only when they can differ from the measured ones.

``verification.cosim.fmi.truth_is_measured`` decides from the plant parameters the master sets
(and the FMU's start values): exact only with every sensing parameter at its exact value and the
"ideal" profile. Then the trace's truth columns are copies of the measured ones; the trace must be
bit for bit the one of a master that reads them (forced here), and with a sensing parameter set the
truth is read (and differs from the measurement).
"""

import numpy as np
import pytest
from fmu_fixtures import built, short_scenario

from plant import config as plant_config
from plant import hardware
from verification.cosim import master
from verification.cosim.fmi import PLANT_SENSING, FmuInstance, truth_is_measured
from verification.fmu.params import plant_parameters

pytestmark = pytest.mark.req("FMU-CMP-001")


def test_the_sensing_list_is_the_plants():
    names = {k.partition("[")[0] for k in PLANT_SENSING}
    assert names == set(plant_config._SENSE_DEFAULTS) | {"dropout_channel", "hardware_profile"}
    assert hardware.PROFILES["ideal"] == {}  # the "ideal" profile fills no field


def test_decision_from_the_parameters(built):
    p = FmuInstance(built.plant, "p")
    try:
        base = plant_parameters(short_scenario(), p.md)
        assert truth_is_measured(base, p.md)
        assert truth_is_measured({}, p.md)  # every start value is exact
        for name, value in (
            ("encoder_resolution", 1e-4),
            ("rate_noise", 1e-3),
            ("resolver_bits", 14),
            ("rate_filter_hz", 100.0),
            ("gyro_bias[2]", 1e-6),
            ("latency_steps", 2),
            ("dropout_channel", "qd[3]"),
            ("hardware_profile", "nominal"),
        ):
            assert not truth_is_measured(dict(base, **{name: value}), p.md), name

        class Other:
            modelName = "SomeoneElsesPlant"
            modelVariables = p.md.modelVariables

        other = Other()
        assert not truth_is_measured(base, other)
    finally:
        p.close()


@pytest.mark.parametrize("profiled", [False, True])
def test_skipped_reads_give_the_same_trace(built, monkeypatch, profiled):
    sc = short_scenario(duration=0.2)
    kw = {"profile": {}} if profiled else {}
    with monkeypatch.context() as mp:
        mp.setattr(master, "truth_is_measured", lambda params, md: False)
        full = master.run_cosim(sc, fmus=(built.plant, built.controller), **kw)
    fast = master.run_cosim(sc, fmus=(built.plant, built.controller), **kw)
    assert fast.meta["status"] == full.meta["status"] == "ok"
    assert list(fast.signals) == list(full.signals)
    for name in full.signals:
        np.testing.assert_array_equal(fast[name], full[name], err_msg=name)
    for m in ("q", "qd", "base_quat", "base_omega"):
        np.testing.assert_array_equal(fast[f"{m}_true"], fast[m])


def test_with_sensing_the_truth_is_read(built):
    sc = short_scenario(duration=0.05)
    sc = sc.replace(hardware=tuple(sorted(dict(sc.hardware, encoder_resolution=1e-3).items())))
    tr = master.run_cosim(sc, fmus=(built.plant, built.controller))
    assert tr.meta["status"] == "ok"
    assert np.max(np.abs(tr["q"] - tr["q_true"])) > 1e-5  # measured (quantised) != truth
    assert np.max(np.abs(tr["q"] - tr["q_true"])) <= 0.5e-3 + 1e-12
