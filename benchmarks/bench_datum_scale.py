"""How far the datum's planar map frame is from true (geodesic) distances, by survey size.

The map frame of a GPS survey is pyproj's azimuthal equidistant projection at the datum
(:mod:`stipp_planner.geo.datum`): distances from the datum are exact, others carry a scale error
that grows with the distance from it. This draws 2,000 random pairs of points in squares of
half-side 1, 5 and 20 km around a datum off Oahu and compares the planar distance of each pair
with the WGS-84 geodesic between them (pyproj ``Geod.inv``, an independent computation). It also
prints the largest angle between the map frame's y axis and true north (the meridian
convergence) on circles of 1 and 5 km around the datum: the error of reading a map-frame heading
as a true (ENU) heading, as ``geo/waypoints`` does.

Run: ``tools/run.sh python benchmarks/bench_datum_scale.py``.
"""

from __future__ import annotations

import argparse

import numpy as np
from pyproj import Geod

from stipp_planner.geo.datum import Datum


def main() -> None:
    """Print the median and largest relative distance error per square."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datum", type=float, nargs=2, default=[21.28, -157.85])
    parser.add_argument("--pairs", type=int, default=2000)
    args = parser.parse_args()
    datum, geod = Datum(*args.datum), Geod(ellps="WGS84")
    rng = np.random.default_rng(0)
    for half in (1000.0, 5000.0, 20000.0):
        p = rng.uniform(-half, half, size=(args.pairs, 2, 2))
        lat, lon = datum.to_geographic(p[..., 0], p[..., 1])
        _, _, geodesic = geod.inv(lon[:, 0], lat[:, 0], lon[:, 1], lat[:, 1])
        planar = np.hypot(*(p[:, 1] - p[:, 0]).T)
        keep = planar > 1.0
        rel = np.abs(planar[keep] - geodesic[keep]) / geodesic[keep]
        print(f"square +-{half / 1000:g} km: |planar - geodesic| / geodesic median "
              f"{np.median(rel):.2e}, max {np.max(rel):.2e} ({keep.sum()} pairs)")
    for radius in (1000.0, 5000.0):
        a = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
        x, y = radius * np.cos(a), radius * np.sin(a)
        lat, lon = datum.to_geographic(x, y)
        xn, yn = datum.to_map(lat + 1e-6, lon)  # a step due north
        convergence = np.degrees(np.arctan2(xn - x, yn - y))
        print(f"circle {radius / 1000:g} km: largest angle between map y and true north "
              f"{np.max(np.abs(convergence)):.4f} deg")


if __name__ == "__main__":
    main()
