"""Poison values, per-sample admission, resource bounds, bags: the core side (issue 16).

No ROS here: the plausibility rules (:mod:`stipp_planner.gp.validation`), the per-sample
admission of a block into a real GP (:mod:`stipp_planner.gp.admission`), the memory estimates
(:mod:`stipp_field_sim.resources`), ``evaluate`` on bags holding poison samples or another
``Sample`` definition, and a refit that fails inside IIG-ST-adaptive.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))
from bagdata import survey_messages, write_survey_bag  # noqa: E402

from stipp_contract.errors import ResourceLimitError  # noqa: E402
from stipp_field_sim.field_sim_node import check_world_memory  # noqa: E402
from stipp_planner.bag import stipp_typestore  # noqa: E402
from stipp_planner.errors import ConfigError, NumericalError  # noqa: E402
from stipp_planner.gp.admission import add_each  # noqa: E402
from stipp_planner.gp.hyperparameters import GPHyperparameters  # noqa: E402
from stipp_planner.gp.posterior import SpatioTemporalGP  # noqa: E402
from stipp_planner.gp.validation import ValueLimits, sample_problem, screen_samples  # noqa: E402
from stipp_planner.nodes.common import SampleGate  # noqa: E402
from stipp_planner.nodes.evaluate_cli import main as evaluate_main  # noqa: E402
from stipp_planner.planning.config import PlannerConfig, planner_config_from_mapping  # noqa: E402

HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
DBL_MAX = sys.float_info.max
TS = stipp_typestore()


@pytest.mark.parametrize("sample,reason", [
    ((100.0, 100.0, 1.0, DBL_MAX, 0.01), "implausible_value"),
    ((100.0, 100.0, 1.0, -DBL_MAX, 0.01), "implausible_value"),
    ((100.0, 100.0, 1.0, 1e300, 0.01), "implausible_value"),
    ((100.0, 100.0, 1.0, -3.4e38, 0.01), "implausible_value"),  # float32 fill sentinel
    ((100.0, 100.0, 1.0, 9.969209968386869e36, 0.01), "implausible_value"),  # NetCDF default
    ((1e300, 100.0, 1.0, 0.5, 0.01), "implausible_position"),
    ((100.0, -DBL_MAX, 1.0, 0.5, 0.01), "implausible_position"),
    ((100.0, 100.0, 1.0, 0.5, DBL_MAX), "bad_noise_variance"),
    ((100.0, 100.0, 1.0, 0.5, 0.0), "bad_noise_variance"),
    ((100.0, 100.0, math.nan, 0.5, 0.01), "non_finite"),
    ((100.0, 100.0, 1.0, math.inf, 0.01), "non_finite"),
], ids=["dbl_max", "-dbl_max", "1e300", "fill_f32", "fill_nc", "x_1e300", "y_-dbl_max",
        "noise_dbl_max", "noise_0", "t_nan", "v_inf"])
def test_poison_sample_is_rejected_by_reason(sample, reason) -> None:
    verdict = sample_problem(*sample)
    assert verdict is not None and verdict[0] == reason, verdict
    assert sample_problem(100.0, 100.0, 1.0, 0.5, 0.01) is None
    assert sample_problem(100.0, 100.0, 1.0, 9.9e5, 0.01) is None  # inside the default 1e6


def test_limits_are_a_parameter() -> None:
    assert sample_problem(0.0, 0.0, 0.0, 5e6, 0.01, ValueLimits(max_abs_value=1e7)) is None
    assert sample_problem(0.0, 0.0, 0.0, 5.0, 0.01, ValueLimits(max_abs_value=1.0))[0] == \
        "implausible_value"
    with pytest.raises(ValueError, match="max_abs_value: expected a finite number > 0"):
        ValueLimits(max_abs_value=math.inf)


def test_gate_rejects_poison_even_with_very_wide_bounds() -> None:
    gate = SampleGate(bounds=(-1e308, 1e308, -1e308, 1e308), frame_id="map")
    assert gate.admit(1e300, 5.0, 1.0, 0.5, 0.01, "map", 10.0)[0] == "implausible_position"
    assert gate.admit(5.0, 5.0, 1.0, DBL_MAX, 0.01, "map", 10.0)[0] == "implausible_value"
    assert gate.admit(5.0, 5.0, 1.0, 0.5, 0.01, "map", 10.0) is None
    assert gate.counts["accepted"] == 1 and gate.rejected == 2


def test_screen_samples_counts_add_up() -> None:
    X = np.array([[1.0, 1, 1], [2, 2, 2], [1e300, 3, 3], [4, 4, 4], [5, 5, 5]])  # noqa: N806
    y = np.array([0.1, -3.4e38, 0.2, math.nan, 0.3])
    keep, counts, details = screen_samples(X, y, np.full(5, 0.01))
    assert keep.tolist() == [True, False, False, False, True]
    assert counts == {"implausible_value": 1, "implausible_position": 1, "non_finite": 1}
    assert keep.sum() + sum(counts.values()) == 5 and len(details) == 3


def test_block_with_one_poison_sample_keeps_the_three_good_ones() -> None:
    """Was: the whole block of 4 refused ("could not add 4 samples"), the map left empty."""
    X = np.array([[100.0, 100, 1], [120, 110, 2], [1e300, 100, 3], [140, 90, 4]])  # noqa: N806
    y = np.array([0.5, 0.6, 0.7, 0.4])
    noise = np.full(4, 0.01)
    whole = SpatioTemporalGP(HYPER)
    with pytest.raises((NumericalError, ValueError)):
        whole.add_observations(X, y, noise)  # the GP refuses the block as a whole
    assert whole.n_observations == 0
    gp = SpatioTemporalGP(HYPER)
    refused = add_each(gp, X, y, noise)
    assert [i for i, _ in refused] == [2]
    assert "not finite" in refused[0][1]
    good = [0, 1, 3]
    assert gp.n_observations == 3
    oracle = SpatioTemporalGP(HYPER)
    oracle.add_observations(X[good], y[good], noise[good])
    q = np.array([[110.0, 100.0, 2.5], [300.0, 300.0, 4.0]])
    np.testing.assert_allclose(gp.predict(q)[0], oracle.predict(q)[0], rtol=1e-12)
    np.testing.assert_array_equal(gp.X, X[good])


def test_dbl_max_value_gives_a_finite_posterior_once_gated() -> None:
    """Was: DBL_MAX next to a normal sample -> non-finite weights -> ValueError on predict."""
    gate = SampleGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map")
    gp = SpatioTemporalGP(HYPER)
    for x, v in ((100.0, 0.5), (105.0, DBL_MAX), (110.0, 1e300), (115.0, -3.4e38)):
        if gate.admit(x, 100.0, 1.0, v, 0.01, "map", 10.0) is None:
            gp.add_observations([[x, 100.0, 1.0]], [v], [0.01])
    assert gp.n_observations == 1 and gate.counts["implausible_value"] == 3
    mean, var = gp.predict(np.array([[100.0, 100.0, 1.0], [400.0, 400.0, 1.0]]))
    assert np.all(np.isfinite(mean.astype(np.float32))) and np.all(np.isfinite(var))


# Resource bounds ---------------------------------------------------------------------------


def test_planner_grid_of_100000_cells_is_refused_with_estimate_and_limit() -> None:
    """Was: survey grid_nx 100000 -> a MemoryError traceback (tens of GiB asked)."""
    with pytest.raises(ResourceLimitError, match=r"100000 x 25 x 50 query grid .* would need "
                       r"about 13.1 GiB, more than max_memory_mb = 4096 \(4 GiB\)"):
        planner_config_from_mapping({"grid_nx": 100000})
    ok = planner_config_from_mapping({"grid_nx": 100000, "max_memory_mb": 20000.0})
    assert ok.memory_estimate() < 20000 * 2**20
    assert PlannerConfig().memory_estimate() < 10 * 2**20  # the paper's config: a few MiB
    assert issubclass(ResourceLimitError, ConfigError)


def _world(**changes: object) -> dict[str, object]:
    values = {"scenario": "advection_diffusion", "ad_resolution": 250,
              "ad_output_resolution": 125, "t_max": 100.0, "ad_dt": 1.0, "grid_nx": 25,
              "grid_ny": 25, "max_memory_mb": 4096.0}
    return values | changes


@pytest.mark.parametrize("changes,text", [
    ({"ad_resolution": 100000}, r"ad_resolution 100000.* would need about 894 GiB"),
    ({"t_max": 1e12}, r"t_max 1e\+12 / ad_dt 1 frames.* would need about"),
    ({"grid_nx": 10000, "grid_ny": 10000}, r"10000 x 10000 ground-truth grid would need"),
], ids=["ad_resolution", "t_max", "grid_10000^2"])
def test_world_sizes_are_checked_before_allocation(changes, text) -> None:
    check_world_memory(_world())  # the paper's world passes
    with pytest.raises(ResourceLimitError, match=text + r".*max_memory_mb = 4096"):
        check_world_memory(_world(**changes))


def test_mapper_posterior_grid_is_checked() -> None:
    from stipp_planner.nodes.mapper_node import check_grid_memory

    check_grid_memory({"grid_nx": 25, "grid_ny": 25, "max_memory_mb": 4096.0}, 10_000)
    with pytest.raises(ResourceLimitError, match="10000 x 10000 posterior grid would need"):
        check_grid_memory({"grid_nx": 10000, "grid_ny": 10000, "max_memory_mb": 4096.0})
    with pytest.raises(ResourceLimitError, match="with 5000 observations"):
        check_grid_memory({"grid_nx": 2000, "grid_ny": 2000, "max_memory_mb": 4096.0}, 5000)


# evaluate ----------------------------------------------------------------------------------


def _poisoned_bag(tmp_path: Path) -> tuple[Path, Path]:
    clean = survey_messages(TS)
    poisoned = survey_messages(TS)
    sample_t = TS.types["stipp_msgs/msg/Sample"]
    header = TS.types["std_msgs/msg/Header"]
    stamp = TS.types["builtin_interfaces/msg/Time"]
    for i, (x, v) in enumerate(((1e300, 0.5), (250.0, DBL_MAX), (260.0, -3.4e38))):
        msg = sample_t(header=header(stamp=stamp(sec=50 + i, nanosec=0), frame_id="map"),
                       x=x, y=250.0, value=v, noise_variance=0.01, sensor_id="probe")
        poisoned.messages.append(("/samples", int((50 + i) * 1e9) + 7,
                                  bytes(TS.serialize_cdr(msg, "stipp_msgs/msg/Sample"))))
    poisoned.messages.sort(key=lambda m: m[1])
    return (write_survey_bag(tmp_path / "clean", clean, TS),
            write_survey_bag(tmp_path / "poisoned", poisoned, TS))


def test_evaluate_skips_poison_samples_with_a_note(tmp_path: Path, capsys) -> None:
    """Was: "Gram matrix ... singular", exit 1, or "internal error", exit 3."""
    clean, poisoned = _poisoned_bag(tmp_path)
    assert evaluate_main([str(clean), "--json", str(tmp_path / "c.json"), "--no-png"]) == 0
    code = evaluate_main([str(poisoned), "--json", str(tmp_path / "p.json"), "--no-png"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert ("evaluate: note: skipped 3 sample(s) with non-finite or implausible numbers: "
            "implausible_position 1") in err
    assert "implausible_value 2" in err
    c = json.loads((tmp_path / "c.json").read_text())
    p = json.loads((tmp_path / "p.json").read_text())
    assert p["n_samples"] == c["n_samples"] == 21
    assert p["metrics"]["rmse_t_max"] == pytest.approx(c["metrics"]["rmse_t_max"], rel=1e-12)


def test_other_sample_definition_is_a_schema_mismatch_not_corruption(tmp_path: Path,
                                                                     capsys) -> None:
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    other_def = "std_msgs/Header header\nfloat32 x\nfloat32 y\nfloat32 value\n"
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(other_def, "stipp_msgs/msg/Sample"))
    text, _ = store.generate_msgdef("stipp_msgs/msg/Sample", ros_version=2)
    path = tmp_path / "old_msgs.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("stipp_msgs/msg/Sample", "ros2msg", text.encode())
        cid = w.register_channel("/samples", "cdr", sid)
        T = store.types  # noqa: N806
        for k in range(5):
            msg = T["stipp_msgs/msg/Sample"](
                header=T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="map"),
                x=float(k), y=1.0, value=0.5)
            w.add_message(cid, log_time=k + 1, publish_time=k + 1,
                          data=bytes(store.serialize_cdr(msg, "stipp_msgs/msg/Sample")))
        w.finish()
    code = evaluate_main([str(path), "--no-png", "--json", str(tmp_path / "e.json"),
                          "--bounds", "0", "10", "0", "10"])
    err = capsys.readouterr().err
    assert code == 1
    line = [ln for ln in err.splitlines() if ln.startswith("evaluate: error:")]
    assert len(line) == 1, err
    assert "schema mismatch on /samples" in line[0] and "x: float32" in line[0]
    assert "corrupted" in line[0] and "(not corrupted)" in line[0]


# Refits -------------------------------------------------------------------------------------


def test_adaptive_refit_failure_keeps_the_last_good_hyperparameters() -> None:
    """A GPyTorch NotPSDError inside IIG-ST-adaptive's refit: the plan is made anyway."""
    import torch
    from linear_operator.utils.cholesky import psd_safe_cholesky
    from linear_operator.utils.errors import NotPSDError

    from stipp_planner.planning.planners import TreePlanner
    from stipp_planner.planning.receding_horizon import SurveyState

    def failing_fit(*_args: object, **_kwargs: object) -> GPHyperparameters:
        # A real NotPSDError from the real library: an indefinite "Gram matrix".
        psd_safe_cholesky(torch.tensor([[1.0, 2.0], [2.0, 1.0]], dtype=torch.float64))
        raise AssertionError("psd_safe_cholesky accepted an indefinite matrix")

    config = PlannerConfig(max_iterations=10, adaptive_min_samples=2, grid_nx=10, grid_ny=10,
                           grid_nt=5)
    planner = TreePlanner("IIG-ST-adaptive", config.hyperparameters(), config,
                          np.random.default_rng(0), adaptive=True, fit=failing_fit, seed=0)
    before = planner.hyperparameters
    state = SurveyState(x=250.0, y=250.0, t=10.0,
                        samples_X=np.array([[250.0, 250.0, 0.0], [260.0, 250.0, 5.0],
                                            [270.0, 250.0, 10.0]]),
                        samples_y=np.array([0.1, 0.2, 0.3]), path_length=20.0,
                        remaining_distance=math.inf, t_max=100.0,
                        bounds=(0.0, 500.0, 0.0, 500.0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        waypoints = planner.plan(state)
    assert waypoints.shape[0] > 0
    assert planner.hyperparameters == before and planner.refit_failures == 1
    assert any(issubclass(w.category, RuntimeWarning) and "NotPSDError" in str(w.message)
               for w in caught)
    assert issubclass(NotPSDError, RuntimeError)
