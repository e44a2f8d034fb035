"""CI's reduced form of ``freeswing verify --model ARM`` for one arm, in its own process (a process
runs the FMUs of one arm build): ``python tests/arm_ci.py TABLE OUT`` reads the reduced form from an
expected-verdict table (tests/data/arms/<arm>.verdicts.toml: model, requirements, sets, seed), runs
it and prints JSON: the feasibility of every failure set of the rule, the verdicts of the reduced
campaign and its wall time."""

import json
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def reduced_form(table_path, out) -> dict:
    """Run the reduced form a verdict table states; returns feasibility, verdicts, wall_s."""
    from verification.fmu.arm_build import arm_build
    from verification.fmu.build import build_fmus
    from verification.harness.arm_requirements import arm_numbers, ssrms_numbers
    from verification.harness.arm_verify import failure_sets, run_arm_verify
    from verification.harness.requirements import load_requirements
    from verification.harness.runners import CosimRunner

    spec = tomllib.loads(Path(table_path).read_text())
    t0 = time.perf_counter()
    if spec["model"]:
        fmu = build_fmus(arm=arm_build(ROOT / spec["model"])).directory
        arm = arm_numbers(str(fmu))
    else:  # the bundled SSRMS, the default build
        fmu = build_fmus().directory
        arm = ssrms_numbers()
    feas = {s.key: ("feasible" if s.feasible else "infeasible") for s in failure_sets(load_requirements(), arm)}
    sets = [(int(k[1]), tuple(int(j) for j in k.split("-F")[1:])) for k in spec["sets"]]
    res = run_arm_verify(
        arm,
        out,
        CosimRunner(fmu),
        fmu_dir=fmu,
        seed=spec["seed"],
        workers=1,
        uids=spec["requirements"],
        sets=sets,
        reduce=True,
    )
    return {"feasibility": feas, "verdicts": res.verdicts(), "wall_s": time.perf_counter() - t0}


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    print(json.dumps(reduced_form(sys.argv[1], sys.argv[2])))
