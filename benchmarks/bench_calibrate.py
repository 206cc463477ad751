"""Calibration speed (issue 12, item 7): a 200-configuration sweep, the default fit.

    CTRFORCE_SOURCE_DIR=$PWD PYTHONPATH=build/test/python .venv/bin/python -m pytest \
        benchmarks/bench_calibrate.py --benchmark-only -p no:cacheprovider

Two-tube robot (Table 1): 13 parameters (2 precurvatures, 1 stiffness ratio, torsion, 6 of
registration, 3 of sensor offset). Three-tube robot (Table 2): 15 parameters. The truth is
perturbed as in tests/python/test_calibrate.py; 0.3 mm noise.
"""

import math
import os
import pathlib

import numpy as np
import pytest

import ctrforce
from ctrforce import sweep
from ctrforce.calibration import modified_robot

ROOT = pathlib.Path(os.environ.get("CTRFORCE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[1]))


def truth_of(nominal):
    """Precurvatures +10 / -10 % alternating, tube 2 stiffness +10 %, Poisson ratio +10 %."""
    t = nominal.tubes
    E = [ti.youngs_modulus * (1.10 if i == 1 else 1.0) for i, ti in enumerate(t)]
    G = [E[i] / (2 * (1 + 1.1 * (ti.youngs_modulus / (2 * ti.shear_modulus) - 1))) for i, ti in enumerate(t)]
    k = [ti.precurvature * (1.10 if i % 2 == 0 else 0.90) for i, ti in enumerate(t)]
    return modified_robot(nominal, precurvature=k, youngs_modulus=E, shear_modulus=G, name="truth")


@pytest.mark.parametrize("robot_file", ["paper_table1.toml", "paper_table2.toml"])
def test_calibrate_200_configurations(benchmark, tmp_path, robot_file):
    nominal = ctrforce.load_robot(str(ROOT / "robots" / robot_file))
    h = math.radians(5) / 2
    axis = np.array([3.0, -2.0, 1.0]) / math.sqrt(14)
    w, x, y, z = math.cos(h), *(math.sin(h) * axis)
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    frame = ctrforce.TrackerFrame(R, [20.0, -8.0, 12.0], "mm", np.array([[0.0, 1e-3, 2.828e-3]]))
    log = tmp_path / "sweep.csv"
    log.write_text(
        sweep.simulate(
            truth_of(nominal),
            sweep.configurations(nominal, 200, seed=3),
            tracker=frame,
            noise_rms_3d=0.3e-3 * 3**0.5,
            seed=4,
        )
    )
    result = benchmark.pedantic(lambda: ctrforce.calibrate(nominal, [log], units="mm"), rounds=3, iterations=1)
    benchmark.extra_info.update(
        parameters=len(result.names),
        iterations=result.iterations,
        solves=result.solves,
        tip_error_after_mm=result.train["after"]["mean_mm"],
    )
    assert result.train["after"]["mean_mm"] < 0.8
