"""Compares the summaries deploy/cross-aarch64.sh wrote: OUT BUS_OK BUILD_S RUN_S.

Prints one JSON object: for `aods sim` (and `aods run`, if its emulated run completed) both
summaries, the number of statistics compared and differing, and the largest relative
difference of any statistic (wall times, pids, domain names and health counters left out).
"""
import json
import os
import sys

SKIPPED = ("wall_s", "domain", "processes", "latency_us", "health")


def stats(summary, prefix=""):
    out = {}
    for key, value in summary.items():
        if key in SKIPPED:
            continue
        name = prefix + key
        if isinstance(value, dict):
            out.update(stats(value, name + "."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[name] = float(value)
    return out


def compare(x86, arm):
    sx, sa = stats(x86), stats(arm)
    common = sorted(set(sx) & set(sa))
    worst, worst_key, differing = 0.0, None, 0
    for key in common:
        a, b = sx[key], sa[key]
        if a != b:
            differing += 1
            rel = abs(a - b) / max(abs(a), abs(b))
            if rel > worst:
                worst, worst_key = rel, key
    return {
        "x86_64": x86,
        "aarch64": arm,
        "statistics_compared": len(common),
        "statistics_differing": differing,
        "largest_relative_difference": worst,
        "largest_relative_difference_in": worst_key,
    }


def main():
    out, bus_ok, build_s, run_s = sys.argv[1], sys.argv[2] == "1", sys.argv[3], sys.argv[4]

    def load(name):
        with open(os.path.join(out, name)) as f:
            return json.load(f)

    result = {"sim": compare(load("sim_x86_64.json"), load("sim_aarch64.json"))}
    if bus_ok:
        result["run"] = compare(load("run_x86_64.json"), load("run_aarch64.json"))
    else:
        with open(os.path.join(out, "run_aarch64.log")) as f:
            log = f.read().strip().splitlines()
        result["run"] = {"completed": False, "last_log_lines": log[-3:]}
    result["cross_build_s"] = int(build_s)
    result["runs_s"] = int(run_s)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
