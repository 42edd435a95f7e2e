"""Every standard scalar type the sample adapter reads: value, variance, stamp (no DDS)."""

from __future__ import annotations

import pytest
from builtin_interfaces.msg import Time
from sensor_msgs.msg import FluidPressure, Illuminance, RelativeHumidity, Temperature
from std_msgs.msg import Float32, Float64

from stipp_planner.errors import ConfigError
from stipp_planner.nodes.scalar_readings import SENSOR_TYPES, scalar_type


@pytest.mark.parametrize("cls, field", [(Temperature, "temperature"),
                                        (FluidPressure, "fluid_pressure"),
                                        (RelativeHumidity, "relative_humidity"),
                                        (Illuminance, "illuminance")])
def test_stamped_types_give_value_variance_and_stamp(cls: type, field: str) -> None:
    t = scalar_type(cls.__name__)
    assert t.message_class() is cls
    msg = cls(**{field: 0.75, "variance": 0.04})
    msg.header.stamp = Time(sec=100, nanosec=500_000_000)
    assert t.read(msg) == (0.75, 0.04, 100.5)
    msg.variance = 0.0  # unknown: the noise parameter is used
    msg.header.stamp = Time()  # never set: timed at receipt
    assert t.read(msg) == (0.75, None, None)


@pytest.mark.parametrize("cls", [Float32, Float64])
def test_std_msgs_types_have_neither_stamp_nor_variance(cls: type) -> None:
    t = scalar_type(f"std_msgs/{cls.__name__}")
    assert t.message_class() is cls and not t.stamped and not t.has_variance
    assert t.read(cls(data=1.5)) == (1.5, None, None)


def test_names() -> None:
    assert len(SENSOR_TYPES) == 6
    assert scalar_type("sensor_msgs/msg/Temperature") is scalar_type("Temperature")
    with pytest.raises(ConfigError, match="sensor_type must be one of"):
        scalar_type("std_msgs/msg/String")
