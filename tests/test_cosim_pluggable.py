"""The controller FMU is pluggable: driven by a plant that is NOT the plant FMU.

The plant here is a hand-written MuJoCo loop on the same MJCF (loaded with mujoco directly, no
``plant`` package, no FMU): base free joint, RK4 at 1 ms, the commanded torques applied at the
active joints only and zero torque at the free-swinging joints 4 and 6. The controller FMU
(task 1, TSMC, eta = 1.5) must bring both passive joints to their targets (+20 deg): the one
long test of the FMU suite (25 s simulated).
"""

import ctypes
import math

import mujoco
import numpy as np
import pytest
from fmu_fixtures import built

from verification.cosim.fmi import FmuInstance
from verification.fmu.build import repo_root

pytestmark = pytest.mark.req("FMU-CMP-001")


def test_controller_fmu_regulates_a_hand_written_mujoco_plant(built):
    model = mujoco.MjModel.from_xml_path(str(repo_root() / "plant" / "models" / "ssrms7.xml"))
    model.opt.timestep = 1e-3
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(model)
    n = model.nu if model.nu else model.njnt - 1
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    data.qpos[7 : 7 + n] = q0
    mujoco.mj_forward(model, data)
    passive = np.array([3, 5])
    target = q0[passive] + math.radians(20.0)

    c = FmuInstance(built.controller, "ctrl-on-foreign-plant")
    try:
        c.initialize(
            {
                "mode": 0,
                "task": 1,
                "eta[1]": 1.5,
                "eta[2]": 1.5,
                "target[4]": float(target[0]),
                "target[6]": float(target[1]),
                # this plant has no drives: its arm's armature is 0 (the FMU's default is the
                # flight arm's 100 kg.m^2, which on a 0.05 kg.m^2 wrist would be a 2000x model error)
                **{f"armature[{i}]": 0.0 for i in range(1, 8)},
            }
        )
        names = (
            [f"q[{i}]" for i in range(1, 8)]
            + [f"qd[{i}]" for i in range(1, 8)]
            + [f"base_quat[{i}]" for i in range(1, 5)]
            + [f"base_omega[{i}]" for i in range(1, 4)]
            + [f"base_vel[{i}]" for i in range(1, 4)]
        )
        vin = (ctypes.c_uint * len(names))(*[c.vr(x) for x in names])
        buf = (ctypes.c_double * len(names))()
        view = np.ctypeslib.as_array(buf)
        vtau = (ctypes.c_uint * 7)(*[c.vr(f"tau[{i}]") for i in range(1, 8)])
        tau = (ctypes.c_double * 7)()
        h, steps = 1e-3, 25000
        errs = []
        for k in range(steps):
            view[0:7] = data.qpos[7:14]
            view[7:14] = data.qvel[6:13]
            view[14:18] = data.qpos[3:7]
            view[18:21] = data.qvel[3:6]
            view[21:24] = data.qvel[0:3]
            c.call("fmi2SetReal", c.fmu.fmi2SetReal, c.c, vin, len(names), buf)
            c.call("fmi2DoStep", c.fmu.fmi2DoStep, c.c, k * h, h, 1)
            c.call("fmi2GetReal", c.fmu.fmi2GetReal, c.c, vtau, 7, tau)
            u = np.array(tau[:])
            assert u[passive].tolist() == [0.0, 0.0]  # no torque at a failed joint
            data.qfrc_applied[6:13] = u
            data.qfrc_applied[6 + passive] = 0.0
            mujoco.mj_step(model, data)
            if k % 100 == 0:
                errs.append(np.degrees(np.abs(data.qpos[7 + passive] - target)))
        errs = np.array(errs)
    finally:
        c.close()
    assert np.all(np.isfinite(errs))
    assert errs[0].min() > 19.0  # started 20 deg away
    assert np.all(errs[-20:] < 0.5), errs[-1]  # converged and stays (last 2 s)
