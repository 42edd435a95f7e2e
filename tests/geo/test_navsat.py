"""Fixes to map positions: no-fix and non-finite fixes rejected and counted."""

from __future__ import annotations

import math

import pytest

from stipp_planner.geo.datum import Datum
from stipp_planner.geo.navsat import FixConverter


def test_a_fix_is_projected() -> None:
    d = Datum(21.28, -157.85)
    conv = FixConverter(d)
    x, y = conv.convert(0, 21.29, -157.84)
    ex, ey = d.to_map(21.29, -157.84)
    assert (x, y) == (float(ex), float(ey))
    assert conv.counts["fixes_accepted"] == 1


@pytest.mark.parametrize("status, lat, lon, reason", [
    (-1, 21.28, -157.85, "no_fix"), (-3, 21.28, -157.85, "no_fix"),
    (0, math.nan, -157.85, "non_finite"), (2, 21.28, math.inf, "non_finite"),
    (0, 91.0, 0.0, "out_of_range")])
def test_rejected_fixes_are_counted(status: int, lat: float, lon: float, reason: str) -> None:
    conv = FixConverter(Datum(21.28, -157.85))
    verdict = conv.convert(status, lat, lon)
    assert verdict[0] == reason
    assert conv.counts[f"fix_rejected_{reason}"] == 1
    assert conv.counts["fixes_accepted"] == 0


def test_an_unset_status_is_used_and_counted() -> None:
    conv = FixConverter(Datum(21.28, -157.85))
    assert conv.convert(-2, 21.281, -157.849) == pytest.approx(
        tuple(float(v) for v in Datum(21.28, -157.85).to_map(21.281, -157.849)))
    assert conv.counts["fixes_status_unknown"] == 1 and conv.counts["fixes_accepted"] == 1
