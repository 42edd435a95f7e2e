r"""One observation of the field: the sample type planner, mapper and simulator share.

The observation of Booth & Carpin, Sec. III-A "Environmental Model":
:math:`y_i = f(\mathbf{x}_i) + \varepsilon_i` with noise variance :math:`\sigma_n^2`. The
simulator's point sensor produces them (``stipp_field_sim.sensor``), a robot's driver publishes
them as ``stipp_msgs/Sample`` (:func:`stipp_contract.ros_io.msg_to_sample`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Sample"]


@dataclass(frozen=True)
class Sample:
    r"""One observation.

    Attributes:
        x: Position x [map units].
        y: Position y [map units].
        t: Time of the observation [time units].
        value: Observed value ``f(x, y, t) + noise`` [field units].
        noise_variance: Variance :math:`\sigma_n^2` of the additive noise [field units^2].
    """

    x: float
    y: float
    t: float
    value: float
    noise_variance: float
