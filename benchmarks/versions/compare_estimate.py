"""Wall-clock time per sample of two builds' `ctrforce estimate` on the same logs, interleaved
(BENCHMARKS.md, issue 26), and whether they write the same estimates.

    python benchmarks/versions/compare_estimate.py OLD_CLI NEW_CLI [--rounds 11]

The logs (the Table 2 robot: the paper's constant tip force with a tip sensor; the moving
distributed load with 15 sensors) are simulated by NEW_CLI into a temporary directory. The
time is the whole command's (process start, reading, writing) over the log's 400 samples.
"""

import argparse
import pathlib
import statistics
import subprocess
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
ROBOT = str(ROOT / "robots" / "paper_table2.toml")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=11)
    a = ap.parse_args()
    moving = ROOT / "scenarios" / "tracking_moving_distributed_15.toml"
    sensors = moving.read_text().split("sensors = [")[1].split("]")[0].replace(" ", "")
    with tempfile.TemporaryDirectory() as tmp:
        logs = {
            "1 point (tip)": (ROOT / "scenarios" / "paper_constant_tip.toml", []),
            "15 points": (moving, ["--sensors", sensors, "--forces", "15"]),
        }
        cases = {}
        for name, (scenario, extra) in logs.items():
            log = f"{tmp}/{len(cases)}.csv"
            subprocess.run([a.new, "simulate", "--robot", ROBOT, "--scenario", str(scenario), "--out", log], check=True)
            cases[name] = ["--log", log, *extra]
        builds = {"old": a.old, "new": a.new}
        for name, args in cases.items():  # the same estimates?
            out = {
                b: subprocess.run([exe, "estimate", "--robot", ROBOT, *args], check=True, capture_output=True).stdout
                for b, exe in builds.items()
            }
            print(f"{name}: estimates {'identical' if out['old'] == out['new'] else 'DIFFER'}")
        times = {(b, c): [] for b in builds for c in cases}
        for _ in range(a.rounds):
            for b, exe in builds.items():
                for c, args in cases.items():
                    t = time.perf_counter()
                    subprocess.run([exe, "estimate", "--robot", ROBOT, *args, "--out", "/dev/null"], check=True)
                    times[(b, c)].append((time.perf_counter() - t) * 1e6 / 400)
        for c in cases:
            old, new = (statistics.median(times[(b, c)]) for b in builds)
            print(f"{c:14s} old {old:8.1f} us/sample, new {new:8.1f} us/sample, new/old {new / old:.2f}")


if __name__ == "__main__":
    main()
