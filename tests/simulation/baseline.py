"""The baseline episodes: headless surveys and the quick suite, reduced to what must not change.

Issue 24, item 0: before the simulation wing, the world factory and the survey loop were
rebuilt, the episodes of ``survey`` (advection, ocean, ``--netcdf``, ``--robots 2``) and of
``experiments run quick`` were committed here (``data/baseline_*.json``); every later change
must reproduce them exactly (``test_baseline_episodes.py``).

Every episode runs with a tree budget that only the iteration cap ends (``max_wall_time``
600 s), so a loaded machine gives the same episode; wall times are dropped from the records.

Regenerate (only when a change of the episodes is intended, and say so in the commit)::

    tools/run.sh python tests/simulation/baseline.py --write
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
#: The real raster of the own-data survey (in the repository).
OAHU = ROOT / "data" / "oc-cci-chlor_a-oahu-monthly.nc"
#: Planner settings of the ``survey`` episodes: iteration-bound, a small grid.
CONFIG = DATA / "baseline_planner.yaml"
#: No wall-time cap binds [s].
NO_WALL_CAP = 600.0

SURVEYS = ("advection", "ocean", "netcdf", "robots2")


def strip_walls(value: Any) -> Any:
    """``value`` without the keys that hold wall times (they differ from run to run)."""
    if isinstance(value, dict):
        return {k: strip_walls(v) for k, v in value.items() if "wall" not in k}
    if isinstance(value, list):
        return [strip_walls(v) for v in value]
    return value


def _cli(argv: list[str], tmp: Path) -> dict[str, Any]:
    from stipp_planner.simulation.survey_cli import main

    out = tmp / "survey.json"
    code = main([*argv, "--quiet", "--json", str(out)])
    if code != 0:
        raise RuntimeError(f"survey {' '.join(argv)} exited {code}")
    info = json.loads(out.read_text(encoding="utf-8"))
    return info


def survey_episode(name: str, tmp: Path) -> dict[str, Any]:
    """The record of one ``survey`` episode (one of :data:`SURVEYS`)."""
    if name == "advection":
        info = _cli(["--planner", "IIG-ST", "--seed", "3", "--config", str(CONFIG)], tmp)
    elif name == "robots2":
        info = _cli(["--robots", "2", "--planner", "IIG-ST", "--seed", "1", "--config",
                     str(CONFIG)], tmp)
    elif name == "netcdf":
        info = _cli(["--netcdf", str(OAHU), "--variable", "chlor_a", "--planner", "IIG-ST",
                     "--seed", "2", "--config", str(CONFIG), "--lengthscales", "20", "60"],
                    tmp)
        info["field"] = {k: v for k, v in info["field"].items() if k not in ("path", "paths")}
    elif name == "ocean":
        from stipp_field_sim.ocean import default_ocean_field
        from stipp_planner.experiments.suites import ocean_scenario
        from stipp_planner.simulation.survey_cli import run
        from stipp_planner.simulation.survey_summary import summary

        sc = ocean_scenario(quick=True)
        cfg = sc.config_for(sc.settings[0]).replace(max_wall_time=NO_WALL_CAP)
        result, metrics = run("IIG-ST", cfg, 4, field_=default_ocean_field())
        info = json.loads(json.dumps(summary(result, metrics)))
    else:
        raise ValueError(f"unknown survey episode {name!r}; expected one of {SURVEYS}")
    return strip_walls(info)


def quick_tasks(tmp: Path) -> list[Any]:
    """The episodes of ``experiments run quick`` (wall cap lifted), in the suite's order."""
    from stipp_planner.experiments.runner import EpisodeTask
    from stipp_planner.experiments.suites import get_suite

    suite = get_suite("quick")
    tasks = []
    for sc0 in suite.scenarios:
        sc = dataclasses.replace(sc0, config=sc0.config.replace(max_wall_time=NO_WALL_CAP))
        for setting in sc.settings:
            for planner in suite.planners:
                for ep in range(suite.episodes):
                    tasks.append(EpisodeTask(suite.name, sc, setting, planner, ep, suite.seed,
                                             str(tmp / f"{sc.name}-{planner}-{ep}.json")))
            for label in sc.coverage_planners:
                tasks.append(EpisodeTask(suite.name, sc, setting, label, 0, suite.seed,
                                         str(tmp / f"{sc.name}-{label}-0.json")))
    return tasks


def quick_episode(task: Any) -> dict[str, Any]:
    """CSV row and JSON detail of one quick-suite episode, wall times dropped."""
    from stipp_planner.experiments.runner import compute_episode

    row, detail = compute_episode(task)
    row.pop("detail")  # where the detail would be written
    # The baseline ran before the world_seed column (issue 30); empty = its one unseeded world.
    if row.get("world_seed") == "":
        row.pop("world_seed")
    return strip_walls(json.loads(json.dumps({"row": row, "detail": detail})))


def fixture_path(name: str) -> Path:
    return DATA / f"baseline_{name}.json"


def build() -> str:
    """The information-gain build the episodes ran on (its arithmetic decides the last bits)."""
    from stipp_planner.gp import native

    return native.describe()


def write_all(tmp: Path) -> None:
    """Compute every baseline episode and write the fixtures."""
    fixture_path("build").write_text(json.dumps({"kernel": build()}) + "\n", encoding="utf-8")
    for name in SURVEYS:
        fixture_path(f"survey_{name}").write_text(
            json.dumps(survey_episode(name, tmp), indent=0, sort_keys=True) + "\n",
            encoding="utf-8")
        print(f"wrote survey {name}", flush=True)
    episodes = [quick_episode(t) for t in quick_tasks(tmp)]
    fixture_path("quick").write_text(json.dumps(episodes, indent=0, sort_keys=True) + "\n",
                                     encoding="utf-8")
    print(f"wrote {len(episodes)} quick episodes", flush=True)


if __name__ == "__main__":
    import tempfile

    if sys.argv[1:] != ["--write"]:
        sys.exit(__doc__)
    with tempfile.TemporaryDirectory() as d:
        write_all(Path(d))
