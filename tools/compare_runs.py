"""Compare two runs of the table1 suite episode by episode, and their Table 1 means.

Usage: python tools/compare_runs.py OLD/episodes.csv NEW/episodes.csv

Prints, as Markdown: how many episodes have bit-identical metrics, per planner; which differ
and whether either run hit the 1 s planning wall cap in them (``plan_wall_max``); and the mean
RMSE at t_max and over all times per scenario, setting and planner in both runs.
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import defaultdict

METRICS = ("rmse_t_max", "rmse_all", "variance_t_max", "variance_all", "n_observations",
           "path_length")
WALL_CAP = 1.0


def load(path: str) -> dict[tuple[str, str, str, str], dict[str, str]]:
    """Episodes by (scenario, setting, planner, episode)."""
    with open(path, newline="") as fh:
        return {(r["scenario"], r["setting"], r["planner"], r["episode"]): r
                for r in csv.DictReader(fh)}


def main(argv: list[str]) -> int:
    """Print the comparison."""
    old, new = load(argv[1]), load(argv[2])
    common = sorted(set(old) & set(new))
    same: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    differing = []
    for key in common:
        a, b = old[key], new[key]
        equal = all(a[m] == b[m] for m in METRICS)
        same[key[2]][0] += equal
        same[key[2]][1] += 1
        if not equal:
            capped = [float(r["plan_wall_max"] or 0.0) >= WALL_CAP for r in (a, b)]
            differing.append((key, capped))
    print(f"{len(common)} episodes in both runs ({len(old)} old, {len(new)} new).\n")
    print("| planner | identical | of |\n|---|---|---|")
    for planner, (n_same, n) in sorted(same.items()):
        print(f"| {planner} | {n_same} | {n} |")
    hit = sum(1 for _, capped in differing if any(capped))
    print(f"\n{len(differing)} episodes differ; in {hit} of them a plan hit the "
          f"{WALL_CAP:g} s wall cap in one of the runs.\n")
    groups: dict[tuple[str, str, str], list[tuple[float, float, float, float]]] = defaultdict(list)
    for key in common:
        a, b = old[key], new[key]
        groups[key[:3]].append((float(a["rmse_t_max"]), float(b["rmse_t_max"]),
                                float(a["rmse_all"]), float(b["rmse_all"])))
    print("| scenario | setting | planner | RMSE t_max old | new | RMSE all old | new |")
    print("|---|---|---|---|---|---|---|")
    for (scenario, setting, planner), rows in sorted(groups.items()):
        cols = [statistics.fmean(c) for c in zip(*rows, strict=True)]
        print(f"| {scenario} | {setting} | {planner} | {cols[0]:.3f} | {cols[1]:.3f} | "
              f"{cols[2]:.3f} | {cols[3]:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
