"""The callback boundary (:class:`stipp_contract.callback_guard.CallbackGuard`) in an rclpy node.

Exceptions nobody foresaw, raised by the real libraries: GPyTorch / linear_operator's
``NotPSDError`` and the compiled gain kernel's ``ValueError``. Without the boundary rclpy's
``spin`` re-raises them and the node's process ends; with it the node keeps spinning, every
failure is counted, and the log has one line per kind (rate-limited).
"""

from __future__ import annotations

import re
import time

import pytest
import rclpy
import torch
from rclpy.executors import SingleThreadedExecutor

from stipp_contract.callback_guard import CallbackGuard

pytestmark = pytest.mark.ros


class _Logger:
    """Collects what the guard logs (the node's real logger prints to stderr as well)."""

    def __init__(self, node: rclpy.node.Node) -> None:
        self.lines: list[str] = []
        self._real = node.get_logger()

    def error(self, text: str) -> None:
        self.lines.append(text)
        self._real.error(text)


def _not_psd() -> None:
    from linear_operator.utils.cholesky import psd_safe_cholesky

    psd_safe_cholesky(torch.tensor([[1.0, 2.0], [2.0, 1.0]], dtype=torch.float64))


def _kernel_value_error() -> None:
    from stipp_planner.gp import native

    # Vectors where matrices belong: ValueError (RuntimeError on a build without the kernel).
    z = torch.zeros(3, dtype=torch.float64)
    native.exact_gain_products(ks_past=z, ks_past_tiles=None, ks_branch=None, f_a=z, lam=z,
                               ks_c=z, f_c=z, coef=z, basis=None, u=z, floor=None, group=1,
                               u_kids=None, threads=1)


@pytest.mark.parametrize("fail,kind", [(_not_psd, "NotPSDError"),
                                       (_kernel_value_error, "(ValueError|RuntimeError)")],
                         ids=["gpytorch_not_psd", "compiled_kernel_value_error"])
def test_a_failing_timer_is_counted_and_the_node_keeps_serving(fail, kind) -> None:
    rclpy.init()
    node = rclpy.create_node("guard_test")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        logger = _Logger(node)
        guard = CallbackGuard(logger, log_period=60.0)
        ticks = {"ok": 0}
        node.create_timer(0.01, guard.wrap("refit", fail))
        node.create_timer(0.01, guard.wrap("other", lambda: ticks.update(ok=ticks["ok"] + 1)))
        deadline = time.monotonic() + 20.0
        while (guard.counts["callback_errors_refit"] < 20 or ticks["ok"] < 20) and \
                time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert guard.counts["callback_errors_refit"] >= 20 and ticks["ok"] >= 20
        assert guard.diagnostics()["callback_errors"] == guard.counts["callback_errors_refit"]
        assert len(logger.lines) == 1, logger.lines  # once per kind within log_period
        assert re.match(f"callback 'refit' failed: {kind}: ", logger.lines[0]), logger.lines
        assert "the node keeps running" in logger.lines[0]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def test_a_failing_service_answers_with_the_error() -> None:
    from stipp_msgs.srv import QueryPosterior

    guard = CallbackGuard(type("L", (), {"error": lambda self, text: None})())

    def broken(request: object, response: object) -> object:
        _not_psd()
        return response

    response = guard.service("query_posterior", broken)(QueryPosterior.Request(),
                                                        QueryPosterior.Response())
    assert response.error.startswith("internal error: NotPSDError: ")
    assert guard.counts["callback_errors_query_posterior"] == 1


def test_keyboard_interrupt_passes_through() -> None:
    guard = CallbackGuard(type("L", (), {"error": lambda self, text: None})())

    def interrupted() -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        guard.wrap("tick", interrupted)()
    assert guard.counts["callback_errors"] == 0
