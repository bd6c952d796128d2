#!/usr/bin/env python3
"""Cairn vs the fastest anchor, per matrix, from a lapbench results CSV.

Usage: compare.py RESULTS.csv [--cairn NAME] [--metric cpu|wall]

Prints one markdown table per kind: size, fastest anchor, its median ms, cairn's median ms,
ratio (cairn / fastest anchor; below 1 means cairn is faster). Anchors are every solver in the
CSV whose name does not start with "cairn". Medians pool all rounds and reps of a solver on a
matrix, as bench.py does; a solver with any failed rep on a matrix is left out there.
"""
import argparse
import csv
import statistics
from collections import defaultdict

SIZES = ["100x100", "500x500", "1000x1000", "2000x2000", "50x5000", "100x10000", "200x20000"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("--cairn", default="cairn")
    ap.add_argument("--metric", choices=["cpu", "wall"], default="cpu")
    a = ap.parse_args()
    col = "cpu_ms" if a.metric == "cpu" else "solve_ms"
    times = defaultdict(list)
    bad = set()
    loads = []
    for r in csv.DictReader(open(a.csv)):
        key = (r["matrix"], r["solver"])
        if r["status"] != "ok" or not r[col]:
            bad.add(key)
            continue
        times[key].append(float(r[col]))
        if r["solver"] == a.cairn and r["load1"]:
            loads.append(float(r["load1"]))
    med = {k: statistics.median(v) for k, v in times.items() if k not in bad}
    kinds = sorted({m.split("_")[0] for m, _ in med})
    worst = 0.0
    for kind in kinds:
        print(f"\n**{kind}** (median {a.metric} ms; ratio = {a.cairn} / fastest anchor)\n")
        print(f"| size | fastest anchor | its ms | {a.cairn} ms | ratio |")
        print("|---|---|---|---|---|")
        for size in SIZES:
            m = f"{kind}_{size}.lapm"
            anchors = [(t, s) for (mm, s), t in med.items() if mm == m and not s.startswith("cairn")]
            if not anchors or (m, a.cairn) not in med:
                continue
            t, s = min(anchors)
            c = med[(m, a.cairn)]
            worst = max(worst, c / t)
            print(f"| {size} | {s} | {t:.3g} | {c:.3g} | {c / t:.2f}x |")
    if loads:
        print(f"\nload average (1 min) during the {a.cairn} runs: {min(loads):.2f}-{max(loads):.2f}; "
              f"worst ratio {worst:.2f}x")


if __name__ == "__main__":
    main()
