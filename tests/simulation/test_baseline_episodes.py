"""The headless surveys and the quick suite repeat the committed baseline episodes exactly.

Issue 24, item 0: the episodes of ``survey`` (advection, ocean, ``--netcdf``, ``--robots 2``)
and of ``experiments run quick`` were recorded before the house was rebuilt
(``baseline.py``, ``data/baseline_*.json``); moving the simulated surveys into their wing,
one world factory and one survey loop must leave every sample, value, plan record and metric
as it was (wall times aside). Exact equality: the runs are iteration-bound and seeded. On a
build of the information-gain kernel other than the one the baseline ran on (another CPU: AVX2
vs AVX-512, or the torch path) the last bits of the gains may differ, so floats there are held to
a relative 1e-9 and everything else (counts, stops, choices) stays exact.
"""

from __future__ import annotations

import json
import math

import pytest
from baseline import SURVEYS, build, fixture_path, quick_episode, quick_tasks, survey_episode


def _load(name: str):
    return json.loads(fixture_path(name).read_text(encoding="utf-8"))


#: Floats equal to the bit on the baseline's own build, to 1e-9 relative on another.
RTOL = 0.0 if build() == json.loads(fixture_path("build").read_text())["kernel"] else 1e-9


def _first_difference(a, b, where: str = "") -> str:
    if isinstance(a, float) and isinstance(b, float) and RTOL and math.isclose(a, b,
                                                                               rel_tol=RTOL):
        return ""
    if type(a) is not type(b):
        return f"{where}: {a!r} != {b!r}"
    if isinstance(a, dict):
        if a.keys() != b.keys():
            return f"{where}: keys {sorted(a.keys() ^ b.keys())} differ"
        return next((d for k in a if (d := _first_difference(a[k], b[k], f"{where}.{k}"))), "")
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} != {len(b)}"
        return next((d for i, (x, y) in enumerate(zip(a, b, strict=True))
                     if (d := _first_difference(x, y, f"{where}[{i}]"))), "")
    same = a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))
    return "" if same else f"{where}: {a!r} != {b!r}"


@pytest.mark.parametrize("name", SURVEYS)
def test_the_survey_repeats_its_baseline(name: str, tmp_path) -> None:
    got = json.loads(json.dumps(survey_episode(name, tmp_path), sort_keys=True))
    diff = _first_difference(got, _load(f"survey_{name}"))
    assert not diff, f"survey {name} differs from its baseline at {diff}"


def test_the_quick_suite_repeats_its_baseline(tmp_path) -> None:
    want = _load("quick")
    tasks = quick_tasks(tmp_path)
    assert len(tasks) == len(want) == 14
    for task, expected in zip(tasks, want, strict=True):
        got = json.loads(json.dumps(quick_episode(task), sort_keys=True))
        diff = _first_difference(got, expected)
        assert not diff, f"quick episode {task.key} differs from its baseline at {diff}"
