"""What the stipp_planner nodes share: sample admission, rejection counters, diagnostics, clocks.

Booth & Carpin, Sec. "Environmental Model": the map is built from observations
``y_i = f(x_i) + eps_i`` with Gaussian noise of positive variance, at space-time points inside
the survey domain and the mission time. A robot's or a simulator's ``samples`` stream can carry
anything, so every node that keeps a training set (mapper, planner) admits samples through one
:class:`SampleGate`: a rejected sample is counted by reason, logged (rate-limited) and never
reaches the GP. The counters are published on ``/diagnostics`` (``diagnostic_msgs``).

The gate itself is plain Python (no rclpy) so its rules are testable without DDS; the
diagnostics and clock helpers below it are node-side.

Every node callback runs inside a :class:`stipp_contract.callback_guard.CallbackGuard`: an
exception nobody foresaw (a ``NotPSDError`` from GPyTorch, a ``RuntimeError`` of the compiled
kernel, a ``MemoryError``) is caught, logged once per kind, counted on ``/diagnostics``, and the
node keeps serving. The land masks of simulated worlds are :mod:`stipp_planner.nodes.world_land`.
"""

from __future__ import annotations

import struct
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from stipp_planner.errors import ConfigError
from stipp_planner.gp.validation import ValueLimits, sample_problem
from stipp_planner.planning.stamp_watch import near_clock, stamp_nanosec_problem

#: Every reason a sample can be rejected for, in the order the checks run.
SAMPLE_REJECT_REASONS: tuple[str, ...] = (
    "wrong_frame_id",
    "invalid_stamp",
    "non_finite",
    "bad_noise_variance",
    "implausible_position",
    "implausible_value",
    "out_of_domain",
    "on_land",
    "stamp_far_from_clock",
    "stamp_before_mission",
    "stamp_in_future",
    "duplicate",
    # Admitted by the gate, then refused by the GP itself (counted by SampleGate.refuse).
    "gp_refused",
    # Admitted, then refused because the exact GP is as large as max_memory_mb allows.
    "over_memory_bound",
)

#: A sample's duplicate key: stamp [ns], x, y.
_KEY = struct.Struct("<qdd")
#: Most distinct sample keys remembered for duplicate detection (a day of 1 kHz sampling fits).
_MAX_SEEN = 10_000_000


@dataclass
class SampleGate:
    """Admission rules for incoming samples, with counters by outcome.

    Attributes:
        bounds: Survey domain ``(xmin, xmax, ymin, ymax)`` [map units] (closed rectangle).
        frame_id: Map frame every sample must be expressed in.
        mission_start: ROS time of survey time 0 [s]; samples stamped earlier than
            ``mission_start - stamp_tolerance`` are rejected.
        stamp_tolerance: Slack on both ends of the admissible stamp window [s].
        is_valid: Optional ``(x, y) -> bool`` predicate, False on land (masked cells).
        limits: Plausible magnitudes of values, positions and noise variances
            (:class:`~stipp_planner.gp.validation.ValueLimits`): finite poison such as
            ``DBL_MAX`` or a fill sentinel is rejected as ``implausible_*``.
        counts: ``"accepted"`` and every reason of :data:`SAMPLE_REJECT_REASONS` -> count.
        awaiting_start: While True (the mission start is still to be set from a sample), a
            stamp more than ``stamp_tolerance`` from ``now`` is rejected as
            ``stamp_far_from_clock`` (:func:`~stipp_planner.planning.stamp_watch.near_clock`).
    """

    bounds: tuple[float, float, float, float]
    frame_id: str
    mission_start: float = 0.0
    stamp_tolerance: float = 1.0
    is_valid: Callable[[float, float], bool] | None = None
    limits: ValueLimits = field(default_factory=ValueLimits)
    counts: Counter[str] = field(default_factory=Counter)
    awaiting_start: bool = False
    _seen: set[bytes] = field(default_factory=set, repr=False)
    _last_key: bytes = field(default=b"", repr=False)

    def __post_init__(self) -> None:
        """Start every counter at zero, so ``/diagnostics`` always lists all reasons."""
        for key in ("accepted", *SAMPLE_REJECT_REASONS):
            self.counts.setdefault(key, 0)

    def check(self, x: float, y: float, stamp: float, value: float, noise_variance: float,
              frame_id: str, now: float, nanosec: int = 0) -> tuple[str, str] | None:
        """Why a sample must be rejected, or ``None`` if it is admissible (nothing recorded).

        Args:
            x: Position x [map units].
            y: Position y [map units].
            stamp: Time the sample was taken, ROS time [s].
            value: Measured value [field units].
            noise_variance: Sensor noise variance [field units^2].
            frame_id: Frame the position is expressed in.
            now: Current ROS time [s].
            nanosec: The stamp's ``nanosec`` field (``[0, 1e9)`` or ``invalid_stamp``).

        Returns:
            ``(reason, detail)`` with ``reason`` from :data:`SAMPLE_REJECT_REASONS`, or ``None``.
        """
        if frame_id != self.frame_id:
            return "wrong_frame_id", f"frame_id {frame_id!r}, expected {self.frame_id!r}"
        bad_stamp = stamp_nanosec_problem(nanosec)
        if bad_stamp is not None:
            return "invalid_stamp", bad_stamp
        poison = sample_problem(x, y, stamp, value, noise_variance, self.limits)
        if poison is not None:
            return poison
        xmin, xmax, ymin, ymax = self.bounds
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            return "out_of_domain", f"({x:g}, {y:g}) outside the domain {self.bounds}"
        if self.is_valid is not None and not self.is_valid(x, y):
            return "on_land", f"({x:g}, {y:g}) is on land (masked cell)"
        if self.awaiting_start and not near_clock(stamp, now, self.stamp_tolerance):
            return ("stamp_far_from_clock",
                    f"stamp {stamp:.3f} s is {stamp - now:+.1f} s from this node's clock "
                    f"({now:.3f} s): it cannot start the mission")
        if stamp < self.mission_start - self.stamp_tolerance:
            return ("stamp_before_mission",
                    f"stamp {stamp:.3f} s before the mission start {self.mission_start:.3f} s")
        if stamp > now + self.stamp_tolerance:
            return "stamp_in_future", f"stamp {stamp:.3f} s is after now ({now:.3f} s)"
        self._last_key = key = self._key(x, y, stamp)  # admit() remembers it
        if key in self._seen:
            return "duplicate", f"a sample at ({x:g}, {y:g}, t={stamp:.3f}) was already accepted"
        return None

    def admit(self, x: float, y: float, stamp: float, value: float, noise_variance: float,
              frame_id: str, now: float, nanosec: int = 0) -> tuple[str, str] | None:
        """Like :meth:`check`, and count the outcome; an accepted sample is remembered."""
        verdict = self.check(x, y, stamp, value, noise_variance, frame_id, now, nanosec)
        if verdict is None:
            self.counts["accepted"] += 1
            if len(self._seen) < _MAX_SEEN:
                self._seen.add(self._last_key)
        else:
            self.counts[verdict[0]] += 1
        return verdict

    def refuse(self, count: int = 1, reason: str = "gp_refused") -> None:
        """Move ``count`` admitted samples from ``accepted`` to ``reason``.

        For samples the gate let through that the GP then refused
        (:func:`~stipp_planner.gp.admission.add_each`), so ``accepted`` stays the number of
        samples in the map and the counters still add up to what arrived.
        """
        self.counts["accepted"] -= count
        self.counts[reason] += count

    def forget_before(self, stamp: float) -> None:
        """Forget the keys of accepted samples stamped before ``stamp`` [s, ROS time].

        Bounds the duplicate memory on long missions (the bounded mapper drops those samples
        anyway); a re-sent older sample is then admitted again and expires in the GP.
        """
        ns = int(round(stamp * 1e9))
        self._seen = {k for k in self._seen if _KEY.unpack(k)[0] >= ns}

    @property
    def rejected(self) -> int:
        """Samples rejected so far, all reasons together."""
        return sum(self.counts[r] for r in SAMPLE_REJECT_REASONS)

    @staticmethod
    def _key(x: float, y: float, stamp: float) -> bytes:
        # Packed (57 bytes per key) rather than a tuple of three numbers (~160 bytes): a window
        # of a 10 kHz sensor is ~10^6 keys. `+ 0.0` makes -0.0 and 0.0 one key, as they were.
        return _KEY.pack(int(round(stamp * 1e9)), float(x) + 0.0, float(y) + 0.0)


def parameter_values(node: Any, changes: list[Any] | None = None) -> dict[str, Any]:
    """Every declared parameter of ``node`` by name, with the pending ``changes`` applied.

    On-set-parameters callbacks validate the whole would-be set, so cross-parameter rules see
    the new values together with the unchanged ones.
    """
    values = {n: p.value for n, p in node.get_parameters_by_prefix("").items()}
    for p in changes or []:
        values[p.name] = p.value
    return values


def sim_clock_unset(node: object) -> bool:
    """Whether the node runs on ``/clock`` (``use_sim_time``) and has not received it yet.

    Until then ROS time reads 0, so samples from the durable history of ``samples`` (a late or
    restarted node) would look "in the future"; nodes hold them back until the clock runs.
    """
    return bool(node.get_parameter("use_sim_time").value) and \
        node.get_clock().now().nanoseconds == 0


class EarlySamples:
    """Samples held back while the simulated clock is not running yet (:func:`sim_clock_unset`).

    They are held until the clock runs, however long that takes: judged against a clock that
    reads 0 they would all be rejected as "in the future", and the durable history of
    ``samples`` is delivered only once. (A restarted node can wait many seconds for its first
    ``/clock`` while the simulator is paused or DDS is still matching.)

    Args:
        max_wait: Wall time after which :meth:`overdue` reports the wait [s].
        max_size: Most samples held; beyond it the oldest are dropped and counted.
    """

    def __init__(self, max_wait: float = 10.0, max_size: int = 100_000) -> None:
        self.max_wait, self.max_size = max_wait, max_size
        self._held: list[object] = []
        self._since: float | None = None
        self.dropped = 0

    def hold(self, msg: object) -> None:
        """Keep ``msg`` for later."""
        if self._since is None:
            self._since = time.monotonic()
        self._held.append(msg)
        if len(self._held) > self.max_size:
            del self._held[0]
            self.dropped += 1

    def hold_if_early(self, node: object, gate: SampleGate, msg: object,
                      item: object | None = None) -> bool:
        """Hold ``msg`` if ``node``'s clock is unset and ``gate`` would call it future.

        The shared first step of every node's sample callback; returns whether it was held.
        ``item`` (default ``msg``) is what is held and later released: a caller that needs
        more than the message back (a fleet planner: the vehicle it came from) holds a tuple.
        """
        from stipp_contract import ros_io

        if not sim_clock_unset(node):
            return False
        stamp = ros_io.stamp_to_seconds(msg.header.stamp)
        early = gate.check(msg.x, msg.y, stamp, msg.value, msg.noise_variance,
                           msg.header.frame_id, 0.0)
        if early is None or early[0] != "stamp_in_future":
            return False
        self.hold(msg if item is None else item)
        return True

    def __len__(self) -> int:
        return len(self._held)

    def overdue(self) -> float:
        """Seconds held beyond ``max_wait`` (0 if none or not yet)."""
        if self._since is None:
            return 0.0
        return max(0.0, time.monotonic() - self._since - self.max_wait)

    def release(self, clock_unset: bool) -> list[object]:
        """The held messages (or items), in arrival order, once the clock runs."""
        if not self._held or clock_unset:
            return []
        held, self._held, self._since = self._held, [], None
        return held


class SamplesAheadOfClock:
    """Samples stamped after ``now`` on simulated time, held until ``/clock`` reaches them.

    ``/clock`` comes on its own topic and can lag the samples (lockstep publishes a replanning
    interval in one burst; a fleet's samples come on several topics; the clock subscription
    keeps only the newest message): judged at once, such a sample would be rejected as in the
    future and lost. A stamp more than ``horizon`` ahead is not a lag: it goes to the gate
    (and is rejected there).

    Args:
        horizon: Most sim time a held stamp may lie ahead of ``now`` [s].
        max_size: Most samples held; beyond it they go to the gate.
    """

    def __init__(self, horizon: float, max_size: int = 100_000) -> None:
        self.horizon, self.max_size = horizon, max_size
        self._held: list[tuple[float, object]] = []

    def hold_if_ahead(self, stamp: float, now: float, tolerance: float, item: object) -> bool:
        """Hold ``item`` (stamped ``stamp``) if it lies beyond ``now + tolerance`` by a lag."""
        if not now + tolerance < stamp <= now + self.horizon or len(self._held) >= self.max_size:
            return False
        self._held.append((stamp, item))
        return True

    def release(self, now: float, tolerance: float) -> list[object]:
        """The held items the clock has reached (``stamp <= now + tolerance``), in order."""
        if not self._held:
            return []
        limit = now + tolerance
        due = [item for stamp, item in self._held if stamp <= limit]
        if due:
            self._held = [held for held in self._held if held[0] > limit]
        return due

    def __len__(self) -> int:
        return len(self._held)


def diagnostic_array(name: str, hardware_id: str, counters: dict[str, int | float | str],
                     stamp: object, message: str = "", level: int | None = None) -> object:
    """A ``diagnostic_msgs/DiagnosticArray`` with one status listing ``counters``.

    Args:
        name: Status name, conventionally ``"<node fully qualified name>: <topic>"``.
        hardware_id: What the status is about (e.g. the sensor or the node).
        counters: Key -> value, published as ``KeyValue`` strings in sorted order.
        stamp: ``builtin_interfaces/Time`` of the array.
        message: Human-readable summary.
        level: ``DiagnosticStatus`` level; OK unless given.

    Returns:
        The message.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus()
    # The field is a byte: an int set here arrives garbled (1 was read back as 34).
    status.level = DiagnosticStatus.OK if level is None else \
        bytes([level]) if isinstance(level, int) else level
    status.name, status.hardware_id, status.message = name, hardware_id, message
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in sorted(counters.items())]
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = [status]
    return array


def hyperparameters_msg(hyper: object, stamp: object) -> object:
    """``stipp_planner.gp.GPHyperparameters`` to ``stipp_msgs/GPHyperparameters``."""
    from stipp_msgs.msg import GPHyperparameters as HyperMsg

    msg = HyperMsg()
    msg.header.stamp = stamp
    for name in ("spatial_kernel", "temporal_kernel"):
        setattr(msg, name, str(getattr(hyper, name)))
    for name in ("spatial_nu", "temporal_nu", "spatial_lengthscale", "temporal_lengthscale",
                 "outputscale", "noise_variance"):
        setattr(msg, name, float(getattr(hyper, name)))
    return msg


class ConfigPublisher:
    """A node's own parameters, latched on ``survey/config`` (``docs/graph.md``).

    ``SurveyConfig.parameters_yaml`` is to hold every parameter of every node, so a recording
    describes its whole survey. field_sim publishes the survey's (scenario, seed, its own
    parameters); the mapper, planner and coverage nodes each publish theirs the same way, as a
    params-file document ``{<node name>: {ros__parameters: {...}}}``, again after every accepted
    parameter change. Each publisher's last message is latched, so a recorder gets one per node;
    :func:`stipp_planner.bag.survey.load_survey` merges them.

    Args:
        node: The node (its parameters are read on every publish).
        planner_param: The parameter whose value is ``SurveyConfig.planner`` (the planner or
            pattern in use), or ``None`` for ``""``.
        seed_param: The parameter whose value is ``SurveyConfig.seed``, or ``None`` for 0.
    """

    def __init__(self, node: Any, planner_param: str | None = None,
                 seed_param: str | None = None) -> None:
        from stipp_contract import ros_io
        from stipp_msgs.msg import SurveyConfig

        self._node, self._planner, self._seed = node, planner_param, seed_param
        self._msg_type = SurveyConfig
        self._pub = node.create_publisher(SurveyConfig, ros_io.TOPIC_SURVEY_CONFIG,
                                          ros_io.QOS_LATCHED)
        node.add_post_set_parameters_callback(lambda _params: self.publish())

    def publish(self) -> None:
        """Publish the node's current parameters."""
        from stipp_contract import ros_io

        values = parameter_values(self._node)
        msg = self._msg_type()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.planner = str(values[self._planner]) if self._planner else ""
        msg.seed = int(values[self._seed]) if self._seed else 0
        msg.parameters_yaml = ros_io.parameters_yaml(self._node.get_name(), values)
        self._pub.publish(msg)


def fleet_namespaces(value: str) -> list[str]:
    """The ``fleet`` parameter as a list of absolute namespaces (empty: a single vehicle).

    Raises:
        ConfigError: If an entry is not absolute or appears twice.
    """
    names = [n.rstrip("/") or "/" for n in value.replace(",", " ").split()]
    bad = [n for n in names if not n.startswith("/")]
    if bad:
        raise ConfigError(f"fleet: expected absolute namespaces (e.g. /robot_0 /robot_1), got "
                          f"{bad}")
    if len(set(names)) != len(names):
        raise ConfigError(f"fleet: a namespace appears twice in {names}")
    return names
