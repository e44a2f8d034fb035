"""The plant FMU adapter refreshes its Boolean outputs only while they can change.

In process, the slave class pythonfmu runs inside the FMU. After every step the Boolean values a
master reads (``failed``, ``meas_valid``) must equal the plant's own 1.0 / 0.0 flags of that step
(its output vector), for failures and dropouts ahead (with a detection latency and a sensing
latency), for a failure at t = 0, and after an FMU state restored to before a change.
"""

import pytest

import plant.freeswing_plant as entry

H = 1e-3


def _slave(params: dict):
    s = entry.FreeFloatingManipulatorSlave(instance_name="flags", resources=None)
    by_name = {r["name"]: r for r in s._vars}
    for name, value in params.items():
        r = by_name[name]
        if r["type"] == "Real":
            s._real[r["vr"]] = value
        else:
            s._other[r["vr"]] = value
    s.exit_initialization_mode()
    assert s._model is not None, [m.msg for m in s.log_queue]
    return s


def _flags(s):
    """(Boolean values as a master reads them, the plant's own flags of the last step)."""
    vrs = list(s._flag_vrs)
    return s.get_boolean(vrs), [s._real[vr] != 0.0 for vr in vrs]


CASES = {
    "failure-ahead-latency": {
        "free_swinging[7]": True,
        "failure_time[7]": 0.0105,
        "detection_latency": 0.0042,
    },
    "failure-at-0": {"free_swinging[4]": True, "free_swinging[6]": True},
    "failure-at-0-latency": {"free_swinging[4]": True, "detection_latency": 0.003},
    "dropout-latency": {
        "dropout_channel": "qd[3]",
        "dropout_start": 0.004,
        "dropout_end": 0.0111,
        "latency_steps": 3,
    },
    "dropout-from-0": {"dropout_channel": "q[2]", "dropout_end": 0.006},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_flags_match_the_plant_at_every_step(case):
    s = _slave(CASES[case])
    seen = set()
    for k in range(30):
        got, want = _flags(s)
        assert got == want, (case, k)
        seen.add(tuple(want))
        assert s.do_step(k * H, H) is True
    got, want = _flags(s)
    assert got == want
    if case not in ("failure-at-0",):
        assert len(seen) >= 2, case  # the flags did change inside the run (the case tests something)
    assert s._flags_until <= 30  # and the refresh stopped before its end


def test_flags_after_a_state_restored_before_the_change():
    s = _slave(CASES["failure-ahead-latency"])
    j7 = [r["vr"] for r in s._vars if r["name"] == "failed[7]"][0]
    i7 = s._flag_vrs.index(j7)
    state = s._get_fmu_state()  # t = 0, joint 7 not failed
    for k in range(25):
        s.do_step(k * H, H)
    assert _flags(s)[0][i7] is True  # failed[7] after 10.5 + 4.2 ms
    s._set_fmu_state(state)
    assert _flags(s)[0][i7] is False
    for k in range(25):
        got, want = _flags(s)
        assert got == want, k
        s.do_step(k * H, H)
    assert _flags(s)[0][i7] is True


def test_settle_bound():
    from plant import PlantConfig

    cfg = PlantConfig(free_swinging=(False,) * 6 + (True,), failure_time=(0.0,) * 6 + (0.5,), detection_latency=0.1)
    k = entry._flags_settle_step(cfg.resolved(7, 8))
    assert 600 <= k <= 600 + 3
    assert entry._flags_settle_step(PlantConfig().resolved(7, 8)) == 0
