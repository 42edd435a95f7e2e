"""Planner and mapper as managed nodes: every transition through their lifecycle services.

``nav2_lifecycle_manager`` is not installable here, so a plain rclpy client (the probe) does
what it would: ``<node>/get_state`` and ``<node>/change_state`` on the installed planner and
mapper, started with ``autostart:=false`` in real processes. Checked in each state: what the
node publishes (``/diagnostics`` from its timers, the latched ``survey/config``), whether its
subscriptions and parameters exist. Absence is checked against a witness (the other node,
active, publishing its diagnostics every second): "nothing from it while the other published
three times", a counted condition, no fixed sleep.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from node_harness import Probe, start_node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from stipp_msgs.msg import SurveyConfig

pytestmark = pytest.mark.ros

NS = "lifecycle"
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Managed:
    """A node's lifecycle services and what it published, as seen by the probe."""

    def __init__(self, probe: Probe, name: str) -> None:
        self.probe, self.name = probe, name
        self.fqn = f"/{NS}/{name}"
        node = probe.node
        self.change = node.create_client(ChangeState, f"{self.fqn}/change_state")
        self.get = node.create_client(GetState, f"{self.fqn}/get_state")

    def state(self) -> str:
        return self.probe.call(self.get, GetState.Request()).current_state.label

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request(transition=Transition(id=transition_id))
        return self.probe.call(self.change, req).success

    def diagnostics(self) -> int:
        """How many /diagnostics arrays carried a status of this node."""
        return sum(1 for a in self.probe.got["diag"]
                   if any(s.hardware_id == self.fqn for s in a.status))

    def configs(self) -> int:
        return sum(1 for c in self.probe.got["config"] if f"{self.name}:" in c.parameters_yaml
                   or f"/{self.name}:" in c.parameters_yaml)

    def subscribes(self, topic: str) -> bool:
        return any(i.node_name == self.name and i.node_namespace == f"/{NS}"
                   for i in self.probe.node.get_subscriptions_info_by_topic(topic))

    def has_parameter(self, name: str) -> bool:
        from rcl_interfaces.srv import ListParameters

        key = f"list:{self.fqn}"
        if key not in self.probe.got:
            self.probe.got[key] = [self.probe.node.create_client(
                ListParameters, f"{self.fqn}/list_parameters")]
        names = self.probe.call(self.probe.got[key][0], ListParameters.Request()).result.names
        return name in names


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("lifecycle_probe")
    p.record(DiagnosticArray, "/diagnostics", 100, "diag")
    p.record(SurveyConfig, f"/{NS}/survey/config", LATCHED, "config")
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def nodes(probe: Probe, tmp_path: Path) -> Iterator[dict[str, Any]]:
    procs = [start_node("stipp_planner", exe, tmp_path, NS, extra=["-p", "autostart:=false"])
             for exe in ("planner", "mapper")]
    try:
        yield {"procs": procs, "planner": Managed(probe, "planner"),
               "mapper": Managed(probe, "mapper")}
    finally:
        for p in procs:
            p.interrupt()
        for p in procs:
            out = p.log_path.read_text(errors="replace")
            assert "Traceback" not in out, out


def quiet_while(probe: Probe, node: Managed, witness: Managed, what: str, n: int = 3) -> None:
    """``node`` publishes no diagnostics while ``witness`` publishes ``n`` more.

    One witness message first, so that anything ``node`` sent before the transition is in.
    """
    first = witness.diagnostics()
    probe.wait(lambda: witness.diagnostics() > first, 30, f"a diagnostics of {witness.name}")
    mine, theirs = node.diagnostics(), witness.diagnostics()
    probe.wait(lambda: witness.diagnostics() >= theirs + n, 30,
               f"{n} diagnostics of {witness.name}")
    assert node.diagnostics() == mine, f"{node.name} published diagnostics while {what}"


def more_from(probe: Probe, node: Managed, what: str, procs: tuple[Any, ...]) -> None:
    count = node.diagnostics()
    probe.wait(lambda: node.diagnostics() > count, 30, f"{node.name}'s diagnostics {what}",
               procs)


def test_every_transition_of_planner_and_mapper(probe: Probe, nodes: dict[str, Any]) -> None:
    planner, mapper = nodes["planner"], nodes["mapper"]
    procs = tuple(nodes["procs"])
    for node in (planner, mapper):
        probe.wait(lambda n=node: n.get.service_is_ready(), 60, f"{node.fqn}/get_state", procs)
        assert node.state() == "unconfigured"
        assert not node.has_parameter("bounds")  # nothing allocated yet
        assert not node.subscribes(f"/{NS}/samples")
    assert planner.diagnostics() == mapper.diagnostics() == 0

    # configure: allocated, inactive, publishing nothing.
    for node in (planner, mapper):
        assert node.transition(Transition.TRANSITION_CONFIGURE)
        assert node.state() == "inactive"
        assert node.has_parameter("bounds")
        probe.wait(lambda n=node: n.subscribes(f"/{NS}/samples"), 30,
                   f"{node.name}'s samples subscription")
    # activate the mapper only: it publishes; the inactive planner does not.
    assert mapper.transition(Transition.TRANSITION_ACTIVATE)
    assert mapper.state() == "active"
    quiet_while(probe, planner, mapper, "inactive")
    assert planner.configs() == 0  # its latched survey/config waits for activation

    # activate the planner: diagnostics and the held latched survey/config come out.
    assert planner.transition(Transition.TRANSITION_ACTIVATE)
    assert planner.state() == "active"
    probe.wait(lambda: planner.diagnostics() >= 2, 30, "the active planner's diagnostics", procs)
    probe.wait(lambda: planner.configs() >= 1, 30, "the planner's survey/config", procs)

    # deactivate each in turn: it stops while the other goes on.
    for node, witness in ((planner, mapper), (mapper, planner)):
        assert node.transition(Transition.TRANSITION_DEACTIVATE)
        assert node.state() == "inactive"
        quiet_while(probe, node, witness, "deactivated")
        assert node.transition(Transition.TRANSITION_ACTIVATE)
        more_from(probe, node, "again", procs)

    # cleanup: entities freed (its subscriptions leave the graph); configure again works.
    for node, witness in ((planner, mapper), (mapper, planner)):
        assert node.transition(Transition.TRANSITION_DEACTIVATE)
        assert node.transition(Transition.TRANSITION_CLEANUP)
        assert node.state() == "unconfigured"
        probe.wait(lambda n=node: not n.subscribes(f"/{NS}/samples"), 30,
                   f"{node.name}'s subscriptions gone", procs)
        quiet_while(probe, node, witness, "cleaned up")
        assert node.transition(Transition.TRANSITION_CONFIGURE)
        assert node.transition(Transition.TRANSITION_ACTIVATE)
        assert node.state() == "active"
        probe.wait(lambda n=node: n.subscribes(f"/{NS}/samples"), 30,
                   f"{node.name}'s subscriptions back", procs)
        more_from(probe, node, "after re-configuring", procs)

    # shutdown: the planner from active, the mapper from inactive; both finalized.
    assert planner.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert mapper.transition(Transition.TRANSITION_DEACTIVATE)
    assert mapper.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    for node in (planner, mapper):
        assert node.state() == "finalized"
        probe.wait(lambda n=node: not n.subscribes(f"/{NS}/samples"), 30,
                   f"{node.name}'s subscriptions gone at shutdown", procs)
    for p in procs:
        assert p.alive(), p.output()


def test_a_misspelt_parameter_fails_configure_not_the_process(probe: Probe,
                                                              tmp_path: Path) -> None:
    proc = start_node("stipp_planner", "planner", tmp_path, NS + "_typo",
                      extra=["-p", "autostart:=false", "-p", "spatial_lenghtscale:=20.0"])
    try:
        node = Managed(probe, "planner")
        node.fqn = f"/{NS}_typo/planner"
        node.change = probe.node.create_client(ChangeState, f"{node.fqn}/change_state")
        node.get = probe.node.create_client(GetState, f"{node.fqn}/get_state")
        probe.wait(node.get.service_is_ready, 60, "get_state", (proc,))
        assert not node.transition(Transition.TRANSITION_CONFIGURE)
        assert node.state() == "unconfigured"
        probe.wait(lambda: "did you mean 'spatial_lengthscale'" in proc.output(), 30,
                   "the configure error", (proc,))
        assert "configure failed" in proc.output()
        # Shutdown from unconfigured (the failed configure left nothing behind).
        assert node.transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert node.state() == "finalized"
        assert proc.alive()
    finally:
        proc.interrupt()
