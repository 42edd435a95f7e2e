"""The mapper's posterior as standard messages RViz and Foxglove draw (``map_view/*``).

Booth & Carpin, Methods A-B: the map is the GP posterior mean and variance at the current
survey time. ``stipp_msgs/FieldGrid`` carries it exactly but no viewer knows that type, so
beside it the mapper publishes the same grid as

* ``map_view/mean``, ``map_view/std`` (``nav_msgs/OccupancyGrid``): each cell scaled linearly
  to 0-100 over ``map_view_mean_range`` / ``map_view_std_range`` (clipped; NaN, i.e. land, is
  -1 "unknown"), the form RViz's Map display and Foxglove's 3D panel draw; non-square cells are
  resampled to square rows (nearest row), since an OccupancyGrid has one resolution;
* ``map_view/mean_image``, ``map_view/std_image`` (``sensor_msgs/Image``, ``32FC1``): the exact
  float32 values, ``height = grid_ny`` rows, row 0 the southern-most (``y = ymin``) as in
  FieldGrid and OccupancyGrid;
* ``map_view/samples`` (``sensor_msgs/PointCloud2``, float32 fields ``x, y, t, value``; ``t`` in
  survey time [s]): the newest ``map_view_max_samples`` samples in the map;
* ``map_view/mean_variance`` (``std_msgs/Float64``): the mean posterior variance over the
  grid's finite cells (the paper's Figure 3 curve, live).

The ranges are parameters, so ``survey/config`` records them with every other mapper
parameter (:class:`~stipp_planner.nodes.common.ConfigPublisher`), and a recorded OccupancyGrid
can be scaled back. All share the posterior's stamp (``t + mission_start``) and ``frame_id``.

The array conversions are pure functions (tested without ROS); :class:`MapView` holds the
parameters and publishers a node wires in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Float64

from stipp_contract import ros_io
from stipp_planner.errors import InvalidInputError

__all__ = [
    "CLOUD_FIELDS",
    "TOPIC_MEAN",
    "TOPIC_MEAN_IMAGE",
    "TOPIC_MEAN_VARIANCE",
    "TOPIC_SAMPLES",
    "TOPIC_STD",
    "TOPIC_STD_IMAGE",
    "VIEW_STREAMS",
    "MapView",
    "check_range",
    "cloud_array",
    "cloud_msg",
    "image_msg",
    "mean_variance",
    "occupancy_data",
    "occupancy_msg",
    "square_cells",
]

TOPIC_MEAN = "map_view/mean"
TOPIC_STD = "map_view/std"
TOPIC_MEAN_IMAGE = "map_view/mean_image"
TOPIC_STD_IMAGE = "map_view/std_image"
TOPIC_SAMPLES = "map_view/samples"
TOPIC_MEAN_VARIANCE = "map_view/mean_variance"
#: Topic -> (message class, ROS type name, QoS): latched state, and the curve with history.
VIEW_STREAMS: dict[str, tuple[type, str, Any]] = {
    TOPIC_MEAN: (OccupancyGrid, "nav_msgs/msg/OccupancyGrid", ros_io.QOS_LATCHED),
    TOPIC_STD: (OccupancyGrid, "nav_msgs/msg/OccupancyGrid", ros_io.QOS_LATCHED),
    TOPIC_MEAN_IMAGE: (Image, "sensor_msgs/msg/Image", ros_io.QOS_LATCHED),
    TOPIC_STD_IMAGE: (Image, "sensor_msgs/msg/Image", ros_io.QOS_LATCHED),
    TOPIC_SAMPLES: (PointCloud2, "sensor_msgs/msg/PointCloud2", ros_io.QOS_LATCHED),
    TOPIC_MEAN_VARIANCE: (Float64, "std_msgs/msg/Float64", ros_io.QOS_HISTORY),
}
#: Field names of ``map_view/samples``, each a float32 (PointField.FLOAT32).
CLOUD_FIELDS = ("x", "y", "t", "value")


# Pure conversions -------------------------------------------------------------------------

def check_range(name: str, value: Sequence[float]) -> tuple[float, float]:
    """A ``[low, high]`` parameter as two finite floats with ``low < high``.

    Raises:
        InvalidInputError: Otherwise, naming the parameter and the value received.
    """
    r = [float(v) for v in value]
    if len(r) != 2 or not all(math.isfinite(v) for v in r) or r[0] >= r[1]:
        raise InvalidInputError(f"{name} must be [low, high] with finite low < high, got {r}")
    return r[0], r[1]


def occupancy_data(values: np.ndarray, low: float, high: float) -> np.ndarray:
    r"""Values scaled linearly to OccupancyGrid cells: ``round(100 (v - low) / (high - low))``.

    Clipped to ``[0, 100]``; a NaN (masked, land) cell is ``-1`` (unknown).

    Args:
        values: Any shape [field units].
        low: Value drawn as 0.
        high: Value drawn as 100.

    Returns:
        ``int8`` array of the same shape.
    """
    v = np.asarray(values, dtype=float)
    scaled = np.clip(np.rint(100.0 * (v - low) / (high - low)), 0, 100)
    return np.where(np.isfinite(v), scaled, -1).astype(np.int8)


def square_cells(values: np.ndarray, bounds: Sequence[float]
                 ) -> tuple[np.ndarray, float]:
    """A ``(ny, nx)`` grid over ``bounds`` on square cells of its x resolution.

    Rows are taken nearest to each new row's centre; a grid whose cells are square already is
    returned unchanged.

    Args:
        values: ``(ny, nx)`` cell values, row 0 at ``ymin``.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].

    Returns:
        ``(values (rows, nx), resolution [map units])``.
    """
    ny, nx = values.shape
    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    dx, dy = (xmax - xmin) / nx, (ymax - ymin) / ny
    if math.isclose(dx, dy, rel_tol=1e-9):
        return values, dx
    rows = max(1, int(round((ymax - ymin) / dx)))
    centres = (np.arange(rows) + 0.5) * dx
    src = np.clip(np.floor(centres / dy).astype(int), 0, ny - 1)
    return values[src], dx


def mean_variance(variance: np.ndarray) -> float:
    """Mean posterior variance over the finite cells (NaN if none) [field units^2]."""
    v = np.asarray(variance, dtype=float)
    finite = v[np.isfinite(v)]
    return float(finite.mean()) if finite.size else math.nan


def cloud_array(X: np.ndarray, y: np.ndarray, max_points: int) -> np.ndarray:  # noqa: N803
    """The newest ``max_points`` samples as a packed float32 ``x, y, t, value`` record array.

    Args:
        X: ``(n, 3)`` sample inputs ``x, y, t`` ([map units], [s of survey time]), in arrival
            order.
        y: ``(n,)`` values [field units].
        max_points: Most points kept (the newest).

    Returns:
        ``(m,)`` structured array, ``m = min(n, max_points)``, 16 bytes per point.
    """
    keep = slice(max(0, X.shape[0] - max_points), None)
    out = np.empty(X[keep].shape[0], dtype=[(f, "<f4") for f in CLOUD_FIELDS])
    out["x"], out["y"], out["t"] = X[keep, 0], X[keep, 1], X[keep, 2]
    out["value"] = y[keep]
    return out


# Messages -----------------------------------------------------------------------------

def _header(msg: Any, frame_id: str, stamp: float) -> Any:
    msg.header.frame_id = frame_id
    msg.header.stamp = ros_io.seconds_to_stamp(stamp)
    return msg


def occupancy_msg(values: np.ndarray, bounds: Sequence[float], value_range: Sequence[float],
                  frame_id: str, stamp: float) -> OccupancyGrid:
    """A ``(ny, nx)`` grid over ``bounds`` as an OccupancyGrid scaled over ``value_range``.

    Args:
        values: ``(ny, nx)`` [field units], row 0 at ``ymin``.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        value_range: ``(low, high)`` drawn as 0 and 100.
        frame_id: Map frame.
        stamp: ROS time [s].
    """
    cells, res = square_cells(np.asarray(values, dtype=float), bounds)
    msg = _header(OccupancyGrid(), frame_id, stamp)
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = float(res)
    msg.info.height, msg.info.width = cells.shape
    msg.info.origin.position.x, msg.info.origin.position.y = float(bounds[0]), float(bounds[2])
    msg.info.origin.orientation.w = 1.0
    msg.data = occupancy_data(cells, *value_range).ravel().tobytes()
    return msg


def image_msg(values: np.ndarray, frame_id: str, stamp: float) -> Image:
    """A ``(ny, nx)`` grid as a ``32FC1`` little-endian Image (exact float32 values)."""
    v = np.ascontiguousarray(values, dtype="<f4")
    msg = _header(Image(), frame_id, stamp)
    msg.height, msg.width = v.shape
    msg.encoding, msg.is_bigendian, msg.step = "32FC1", 0, 4 * v.shape[1]
    msg.data = v.tobytes()
    return msg


def cloud_msg(points: np.ndarray, frame_id: str, stamp: float) -> PointCloud2:
    """A :func:`cloud_array` as an unordered PointCloud2 (``height = 1``)."""
    msg = _header(PointCloud2(), frame_id, stamp)
    msg.height, msg.width = 1, int(points.shape[0])
    msg.fields = [PointField(name=f, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, f in enumerate(CLOUD_FIELDS)]
    msg.is_bigendian, msg.point_step = False, 4 * len(CLOUD_FIELDS)
    msg.row_step, msg.is_dense = msg.point_step * msg.width, True
    msg.data = points.tobytes()
    return msg


# Node side ----------------------------------------------------------------------------

class MapView:
    """The ``map_view/*`` publishers of a node, its parameters and their rate and size limits.

    Declares ``map_view`` (on/off), ``map_view_period``, ``map_view_mean_range``,
    ``map_view_std_range``, ``map_view_max_cells`` and ``map_view_max_samples`` on ``node``
    and checks the ranges in its own on-set-parameters callback. The node :meth:`offer` s each
    posterior it computes; a wall timer of ``map_view_period`` publishes the newest one not yet
    published, so the views never outpace the period and the last posterior is always shown.

    Args:
        node: The (mapper) node.
        wrap: Wraps the timer callback (the node's
            :class:`~stipp_contract.callback_guard.CallbackGuard`), or None.
    """

    def __init__(self, node: Any, wrap: Any = None) -> None:
        d = ros_io.declare
        d(node, "map_view", True, "publish the posterior as standard messages on map_view/* "
          "(OccupancyGrid, Image, PointCloud2, Float64) for RViz and Foxglove")
        d(node, "map_view_period", 1.0, "least wall time between two map_view updates [s]",
          0.01, 1e6, read_only=True)
        d(node, "map_view_mean_range", [-2.0, 2.0],
          "[low, high] of map_view/mean drawn as OccupancyGrid 0 and 100 [field units]")
        d(node, "map_view_std_range", [0.0, 1.0],
          "[low, high] of map_view/std drawn as OccupancyGrid 0 and 100 [field units]")
        d(node, "map_view_max_cells", 250_000,
          "largest posterior grid published on map_view (larger: skipped, counted) [cells]",
          1, 100_000_000)
        d(node, "map_view_max_samples", 100_000,
          "newest samples in map_view/samples [points]", 0, 100_000_000)
        self._node = node
        self.skipped = 0  # grid views not published: larger than map_view_max_cells
        self.published = 0
        self._offered: tuple[Any, ...] | None = None
        for name in ("map_view_mean_range", "map_view_std_range"):
            check_range(name, node.get_parameter(name).value)
        node.add_on_set_parameters_callback(self._on_set_parameters)
        self._pubs = {topic: node.create_publisher(cls, topic, qos)
                      for topic, (cls, _, qos) in VIEW_STREAMS.items()}
        callback = self.publish_offered if wrap is None else wrap("map_view",
                                                                   self.publish_offered)
        node.create_timer(node.get_parameter("map_view_period").value, callback,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        for p in params:
            if p.name in ("map_view_mean_range", "map_view_std_range"):
                try:
                    check_range(p.name, p.value)
                except InvalidInputError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    @property
    def enabled(self) -> bool:
        """The ``map_view`` parameter."""
        return bool(self._node.get_parameter("map_view").value)

    def offer(self, mean: np.ndarray, variance: np.ndarray, bounds: Sequence[float],
              frame_id: str, stamp: float, samples_X: np.ndarray,  # noqa: N803
              samples_y: np.ndarray) -> None:
        """Keep one posterior for the next publication (the newest offer wins).

        Args:
            mean: ``(ny, nx)`` posterior mean [field units].
            variance: ``(ny, nx)`` posterior variance [field units^2].
            bounds: ``(xmin, xmax, ymin, ymax)`` of the grid [map units].
            frame_id: Map frame.
            stamp: ROS time of the posterior [s].
            samples_X: ``(n, 3)`` the samples in that posterior, ``x, y, t`` (survey time [s]).
            samples_y: ``(n,)`` their values [field units].
        """
        self._offered = (mean, variance, tuple(bounds), frame_id, stamp, samples_X, samples_y)

    def publish_offered(self) -> None:
        """Publish every view of the newest offered posterior, if any and if on."""
        offered, self._offered = self._offered, None
        if offered is None or not self.enabled:
            return
        mean, variance, bounds, frame_id, stamp, samples_X, samples_y = offered  # noqa: N806
        p = self._node.get_parameter
        std = np.sqrt(np.maximum(variance, 0.0))
        if mean.size <= p("map_view_max_cells").value:
            mean_range = check_range("map_view_mean_range", p("map_view_mean_range").value)
            std_range = check_range("map_view_std_range", p("map_view_std_range").value)
            pubs = self._pubs
            pubs[TOPIC_MEAN].publish(occupancy_msg(mean, bounds, mean_range, frame_id, stamp))
            pubs[TOPIC_STD].publish(occupancy_msg(std, bounds, std_range, frame_id, stamp))
            pubs[TOPIC_MEAN_IMAGE].publish(image_msg(mean, frame_id, stamp))
            pubs[TOPIC_STD_IMAGE].publish(image_msg(std, frame_id, stamp))
        else:
            self.skipped += 1
            self._node.get_logger().warn(
                f"map_view: grid of {mean.size} cells > map_view_max_cells "
                f"{p('map_view_max_cells').value}: grids not published",
                throttle_duration_sec=60.0)
        points = cloud_array(samples_X, samples_y, p("map_view_max_samples").value)
        self._pubs[TOPIC_SAMPLES].publish(cloud_msg(points, frame_id, stamp))
        self._pubs[TOPIC_MEAN_VARIANCE].publish(Float64(data=mean_variance(variance)))
        self.published += 1
