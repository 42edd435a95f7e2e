"""The continuous-sensing study: paired arms on one vehicle rate, resume, summary, fingerprints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.cli import main
from stipp_planner.experiments.leg_sensing import ARMS, arm_task, run_leg_study, study_scenarios
from stipp_planner.experiments.runner import read_episodes
from stipp_planner.experiments.suites import get_suite


def test_study_runs_every_arm_on_the_same_readings_and_resumes(tmp_path, capsys) -> None:  # noqa: ANN001
    out = tmp_path / "legs"
    assert main(["leg-sensing", "--out", str(out), "--episodes", "1", "--quick",
                 "--scenarios", "advection"]) == 0
    rows = read_episodes(out / "episodes.csv")
    assert sorted(r["planner"] for r in rows) == sorted(ARMS)
    # t_max 40 in the quick scenario, one reading per time unit: 41 readings for every arm.
    assert {r["n_observations"] for r in rows} == {"41"}
    for r in rows:
        assert not Path(r["detail"]).is_absolute()
        detail = json.loads((out / r["detail"]).read_text())
        times = [s[2] for s in detail["samples"]]
        assert times == pytest.approx([float(t) for t in range(41)])
    summary = (out / "summary.md").read_text()
    assert "IIG-ST along_legs - IIG-ST nodes" in summary
    assert "IIG-ST along_legs - IIG along_legs" in summary
    assert "see " in capsys.readouterr().out
    # A rerun with one more episode keeps the first and adds one per arm.
    run_leg_study(out, episodes=2, scenarios=["advection"], quick=True, log=lambda _: None)
    again = read_episodes(out / "episodes.csv")
    assert len(again) == 6 and again[:3] == rows


def test_arms_differ_only_in_the_planner_model(tmp_path) -> None:  # noqa: ANN001
    sc = study_scenarios(["ocean"])[0]
    setting = sc.settings[0]
    tasks = {arm: arm_task(sc, setting, arm, 3, 1.0, 7, tmp_path) for arm in ARMS}
    assert {t.sample_interval for t in tasks.values()} == {1.0}
    assert {t.episode for t in tasks.values()} == {3}
    assert tasks["IIG-ST nodes"].scenario.config.sensing == "nodes"
    legs = tasks["IIG-ST along_legs"].scenario.config
    assert (legs.sensing, legs.sample_interval, legs.readings_per_leg) == ("along_legs", 1.0, 7)
    assert tasks["IIG along_legs"].planner == "IIG"
    assert sc.config.max_wall_time == 60.0
    with pytest.raises(ConfigError, match="unknown arm"):
        arm_task(sc, setting, "IIG nodes?", 0, 1.0, 7, tmp_path)
    with pytest.raises(ConfigError, match="whole multiple"):
        arm_task(sc, setting, "IIG-ST along_legs", 0, 0.3, 7, tmp_path)
    with pytest.raises(ConfigError, match="unknown scenario"):
        study_scenarios(["lake"])


def test_built_in_fingerprints_leave_out_the_sensing_defaults() -> None:
    for name in ("quick", "table1"):
        for sc in get_suite(name).fingerprint()["scenarios"]:
            assert not {"sensing", "sample_interval", "sample_spacing"} & set(sc["config"])
