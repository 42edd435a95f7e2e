"""Maps on a field day, on installed nodes over DDS (issue 25, item 9).

Before: in the netcdf graph the mapper rejected water samples at the domain's northern edge as
``on_land`` while the planner took them (field_sim's map ended at y = 73.29 of 74.13 km, and the
mapper intersected it with the raster's land), and a mapper given an OccupancyGrid it refused
(a NaN origin, another frame off the domain) only logged it. Now field_sim, the planner and the
mapper judge a raster world by its own land (``nodes.free_space``) and the mapper counts every
map it refuses (``map_rejected``) and keeps mapping.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from node_harness import (
    Probe,
    assert_healthy,
    diagnostics_values,
    start_node,
    stop_graph,
    write_params,
)
from stipp_testing import data_file

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_field_sim.worlds import RasterSource, WorldSpec, land_mask_spec, make_world
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 100.0, 0.0, 100.0)


def grid(origin: tuple[float, float], frame: str = "map") -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.info.resolution, msg.info.width, msg.info.height = 10.0, 10, 10
    msg.info.origin.position.x, msg.info.origin.position.y = origin
    msg.info.origin.orientation.w = 1.0
    msg.data = [0] * 100
    return msg


def test_a_refused_map_is_counted_and_the_mapper_keeps_mapping(tmp_path: Path) -> None:
    ns = "field_day_bad_map"
    fqn = f"/{ns}/mapper"
    probe = Probe("field_day_bad_map_probe")
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 10.0
    params = write_params(tmp_path / "mapper.yaml", "mapper", bounds=list(BOUNDS),
                          mission_start=t0, grid_nx=5, grid_ny=5)
    pub_map = probe.node.create_publisher(OccupancyGrid, f"/{ns}/map", ros_io.QOS_MAP)
    pub_map.publish(grid((math.nan, 0.0)))  # latched: the mapper gets it when it starts
    proc = start_node("stipp_planner", "mapper", tmp_path, ns, params)
    try:
        diag = probe.record(DiagnosticArray, "/diagnostics", 100)
        pub = probe.node.create_publisher(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES)
        probe.wait(lambda: pub.get_subscription_count() > 0, 60, "the mapper", (proc,))

        def counts() -> dict[str, str]:
            return diagnostics_values(diag, f"{fqn}: samples")

        def sent(n: int, t: float) -> None:
            for i in range(n):
                pub.publish(ros_io.sample_to_msg(
                    Sample(10.0 + 7.0 * i, 50.0, t + 0.1 * i, 0.5, 0.01), "map", "bad_map"))

        probe.wait(lambda: counts().get("map_rejected") == "1"
                   and "rejected map: map: origin (nan, 0.0)" in proc.output(), 60,
                   "the NaN map counted and logged", (proc,))
        sent(3, t0 + 1.0)
        probe.wait(lambda: counts().get("samples_in_gp") == "3", 60, "3 samples mapped", (proc,))
        # Another frame's map, off the domain: refused too, and the samples still go in.
        pub_map.publish(grid((5000.0, 5000.0), "utm"))
        # Counted; its log line may fall in the first's 10 s throttle window.
        probe.wait(lambda: counts().get("map_rejected") == "2", 60, "the off-domain map",
                   (proc,))
        sent(2, t0 + 2.0)
        probe.wait(lambda: counts().get("samples_in_gp") == "5", 60, "5 samples mapped", (proc,))
        c = counts()
        assert c["on_land"] == "0" and c["accepted"] == "5", c
        assert proc.alive() and "Traceback" not in proc.output()
    finally:
        proc.interrupt()
        probe.close()


def edge_points(field: Any, msg: OccupancyGrid) -> np.ndarray:
    """Where the edge cells of field_sim's map are judged, the northern boundary, land cells."""
    b = field.bounds
    info = msg.info
    res = info.resolution
    cx = np.minimum(b[0] + (np.arange(info.width) + 0.5) * res, b[1])
    cy = np.minimum(b[2] + (np.arange(info.height) + 0.5) * res, b[3])
    pts = [(x, y) for x in cx for y in (cy[0], cy[-1], b[3])]
    pts += [(x, y) for y in cy[1:-1] for x in (cx[0], cx[-1], b[1])]
    land = field.land
    iy, ix = np.nonzero(land)
    pts += [(field.x[j], field.y[i]) for i, j in zip(iy[::5], ix[::5], strict=True)]
    return np.asarray(pts, dtype=float)


def test_field_sim_planner_and_mapper_judge_the_edge_cells_alike(tmp_path: Path) -> None:
    source = RasterSource(str(data_file("oc-cci-chlor_a-oahu-monthly.nc")), "chlor_a", None)
    field = make_world(WorldSpec("netcdf", raster=source))
    b = [float(v) for v in field.bounds]
    sim = write_params(tmp_path / "field_sim.yaml", "field_sim", scenario="netcdf",
                       netcdf=source.path, variable="chlor_a", t_max=124.0,
                       sampling_interval=31.0, replanning_interval=62.0, clock_step=7.75,
                       start_x=5.0, start_y=5.0,
                       planner_wait_timeout=600.0)
    mask = land_mask_spec(source)
    planner_params = write_params(tmp_path / "planner.yaml", "planner", bounds=b,
                                  land_mask=mask, t_max=1e6, max_iterations=10, grid_nx=6,
                                  grid_ny=6, grid_nt=3, max_speed=1.0, planning_horizon=5.0,
                                  near_radius=5.0, sample_wait_timeout=1e6,
                                  stamp_tolerance=60.0)
    # stamp_tolerance: under load a burst may be judged seconds after it was stamped.
    mapper_params = write_params(tmp_path / "mapper.yaml", "mapper", bounds=b, land_mask=mask,
                                 grid_nx=5, grid_ny=5, stamp_tolerance=60.0)
    remap = ["-r", "map:=/field_day_edges_sim/map"]  # field_sim's latched map, as in a graph
    probe = Probe("field_day_edges_probe")
    procs = [start_node("stipp_field_sim", "field_sim", tmp_path, "field_day_edges_sim", sim)]
    try:
        maps = probe.record(OccupancyGrid, "/field_day_edges_sim/map", ros_io.QOS_MAP)
        probe.wait(lambda: len(maps) >= 1, 120, "field_sim's map", tuple(procs))
        msg = maps[0]
        assert msg.info.height * msg.info.resolution >= b[3] - 1e-9 * msg.info.resolution
        procs += [start_node("stipp_planner", exe, tmp_path, "field_day_edges", p, remap)
                  for exe, p in (("planner", planner_params), ("mapper", mapper_params))]
        node = probe.node
        diag = probe.record(DiagnosticArray, "/diagnostics", 100)
        pub = node.create_publisher(SampleMsg, "/field_day_edges/samples", ros_io.QOS_SAMPLES)
        pub_pose = node.create_publisher(PoseStamped, "/field_day_edges/vehicle/pose", 10)
        probe.wait(lambda: pub.get_subscription_count() >= 2
                   and all(f"map {msg.info.width} x {msg.info.height} cells" in p.output()
                           for p in procs[1:]), 60, "planner and mapper with the map",
                   tuple(procs))

        def now() -> float:
            return node.get_clock().now().nanoseconds * 1e-9

        pts = edge_points(field, msg)
        water = field.is_valid(pts[:, 0], pts[:, 1])
        n_land = int((~water).sum())
        assert 0 < n_land < len(pts) and water[-len(pts):].any()
        pub_pose.publish(ros_io.pose_msg(5.0, 5.0, now(), "map"))
        t = now()
        for i, (x, y) in enumerate(pts):
            pub.publish(ros_io.sample_to_msg(Sample(float(x), float(y), t + 0.01 * i, 0.5,
                                                    0.01), "map", "edges"))
        last = [time.monotonic()]

        def judged(fqn: str) -> bool:
            if time.monotonic() - last[0] >= 0.2:  # the planner's pose, fresh
                pub_pose.publish(ros_io.pose_msg(5.0, 5.0, now(), "map"))
                last[0] = time.monotonic()
            c = diagnostics_values(diag, f"{fqn}: samples")
            return int(c.get("on_land", -1)) + int(c.get("accepted", -1)) >= len(pts)

        for name in ("planner", "mapper"):
            probe.wait(lambda f=f"/field_day_edges/{name}": judged(f), 60,
                       f"the {name} to judge {len(pts)} samples", tuple(procs))
        for name in ("planner", "mapper"):
            c = diagnostics_values(diag, f"/field_day_edges/{name}: samples")
            assert (int(c["on_land"]), int(c["accepted"])) == (n_land, len(pts) - n_land), \
                (name, c)
        assert_healthy(procs)
    finally:
        stop_graph(procs, probe)
