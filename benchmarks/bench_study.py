"""Study engine speed (issue 14, item 5): a 200-run study on 1 and 2 local Dask workers, and
serially in the calling process, in one pytest run.

    CTRFORCE_SOURCE_DIR=$PWD PYTHONPATH=build/test/python .venv/bin/python -m pytest \
        benchmarks/bench_study.py --benchmark-only -p no:cacheprovider

The study: Table 2 robot, 25 random configurations x 2 layouts ([1], [0.5, 1]) x 2 noise levels
(0.25, 0.5 mm) x 2 methods (iekf, kpcs) = 200 runs in 100 tasks of 150 samples (Cosserat truth,
then both estimators on the same log). The cluster is started outside the timed region (its
start-up is timed on its own: test_cluster_start_up); efficiency = T(1 worker) / (2 T(2 workers)).
"""

import os
import pathlib

import pytest

from ctrforce import study

ROOT = pathlib.Path(os.environ.get("CTRFORCE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[1]))

SPEC = f"""
name = "benchmark: 200 runs"
robot = "{ROOT / "robots" / "paper_table2.toml"}"
seed = 11
samples = 150
skip = 20
[configurations]
source = "random"
count = 25
[load]
type = "tip"
magnitude = {{ distribution = "uniform", low = 0.01, high = 0.04 }}
direction = "lateral"
[sensors]
layouts = [[1.0], [0.5, 1.0]]
[noise]
levels_rms_3d = [0.25e-3, 0.5e-3]
[[method]]
name = "iekf"
[[method]]
name = "kpcs"
"""


@pytest.fixture(scope="module")
def spec():
    s = study.parse_spec(SPEC, "bench_study")
    assert s.run_count == 200
    return s


def test_serial(benchmark, spec):
    result = benchmark.pedantic(study.run, args=(spec,), kwargs={"workers": 0}, rounds=3, iterations=1)
    assert len(result.runs) == 200


@pytest.mark.parametrize("workers", [1, 2])
def test_local_cluster(benchmark, spec, workers):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            study.run(spec, client=client)  # warm the workers (imports, robot parse)
            result = benchmark.pedantic(study.run, args=(spec,), kwargs={"client": client}, rounds=3, iterations=1)
    assert len(result.runs) == 200


def test_cluster_start_up(benchmark):
    from distributed import Client, LocalCluster

    def start_stop():
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            with Client(cluster):
                pass

    benchmark.pedantic(start_stop, rounds=3, iterations=1)
