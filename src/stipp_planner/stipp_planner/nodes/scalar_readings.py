"""Standard scalar sensor messages as readings: value, noise variance, time.

Sensor drivers publish standard messages, not ``stipp_msgs/Sample``. Each type here maps to a
reading ``(value, variance or None, stamp or None)``:

==============================  =====================  ==========  =====================
type                            value field            variance    time
==============================  =====================  ==========  =====================
``std_msgs/Float32``            ``data``               parameter   receipt (no header)
``std_msgs/Float64``            ``data``               parameter   receipt (no header)
``sensor_msgs/Temperature``     ``temperature`` [degC]  ``variance``  ``header.stamp``
``sensor_msgs/FluidPressure``   ``fluid_pressure`` [Pa] ``variance``  ``header.stamp``
``sensor_msgs/RelativeHumidity`` ``relative_humidity``  ``variance``  ``header.stamp``
``sensor_msgs/Illuminance``     ``illuminance`` [lx]   ``variance``  ``header.stamp``
==============================  =====================  ==========  =====================

A ``variance`` of 0 means "unknown" in sensor_msgs; then the ``noise_variance`` parameter is
used, as for the std_msgs types. A message without a header is timed at its receipt, on the
node's clock (ROS time, ``/clock`` under ``use_sim_time``): a driver that buffers readings
should publish a stamped type instead. A stamped reading with a zero stamp (a driver that
never set it) is timed at receipt too, and counted as ``unstamped``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from stipp_planner.errors import ConfigError

__all__ = ["SENSOR_TYPES", "ScalarType", "scalar_type"]


@dataclass(frozen=True)
class ScalarType:
    """How to read one message type.

    Attributes:
        name: ``package/msg/Type``.
        value_field: Field holding the measured value.
        has_variance: Whether the message has a ``variance`` field.
        stamped: Whether it has a ``header`` whose stamp times the reading.
    """

    name: str
    value_field: str
    has_variance: bool
    stamped: bool

    def message_class(self) -> Any:
        """The message class (imported on use)."""
        import importlib

        pkg, _, cls = self.name.split("/")
        return getattr(importlib.import_module(f"{pkg}.msg"), cls)

    def read(self, msg: Any) -> tuple[float, float | None, float | None]:
        """``(value, variance or None, stamp [s] or None)`` of a message.

        ``variance`` is None where the type has none or it is 0 (unknown); ``stamp`` is None
        where the type has no header or the stamp is zero.
        """
        value = float(getattr(msg, self.value_field))
        variance = float(msg.variance) if self.has_variance else None
        if variance == 0.0:
            variance = None
        stamp = None
        if self.stamped:
            s = msg.header.stamp
            stamp = None if s.sec == 0 and s.nanosec == 0 else s.sec + s.nanosec * 1e-9
        return value, variance, stamp


SENSOR_TYPES: dict[str, ScalarType] = {t.name: t for t in (
    ScalarType("std_msgs/msg/Float32", "data", False, False),
    ScalarType("std_msgs/msg/Float64", "data", False, False),
    ScalarType("sensor_msgs/msg/Temperature", "temperature", True, True),
    ScalarType("sensor_msgs/msg/FluidPressure", "fluid_pressure", True, True),
    ScalarType("sensor_msgs/msg/RelativeHumidity", "relative_humidity", True, True),
    ScalarType("sensor_msgs/msg/Illuminance", "illuminance", True, True),
)}


def scalar_type(name: str) -> ScalarType:
    """The :class:`ScalarType` named ``pkg/msg/Type``, ``pkg/Type`` or ``Type``.

    Raises:
        ConfigError: If it is not one of :data:`SENSOR_TYPES`.
    """
    for t in SENSOR_TYPES.values():
        pkg, _, cls = t.name.split("/")
        if name in (t.name, f"{pkg}/{cls}", cls):
            return t
    raise ConfigError(f"sensor_type must be one of {sorted(SENSOR_TYPES)} (or pkg/Type, "
                      f"Type), got {name!r}")
