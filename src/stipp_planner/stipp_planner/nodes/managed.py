"""Managed (lifecycle) nodes: the plumbing the planner and the mapper share.

Nav2's servers are managed nodes that ``nav2_lifecycle_manager`` brings up; stipp's planner and
mapper are too (``rclpy.lifecycle``; ROS 2 node lifecycle design, nav2 ``LifecycleNode``). A
node puts what it builds in ``_allocate()`` (its former ``__init__`` body: parameters,
publishers, subscriptions, timers, services, state); this class

* **configure** runs ``_allocate()`` (an error fails the transition, logged, and leaves nothing
  behind), then stops the timers it made;
* **activate** enables the publishers (a latched message published while inactive, such as
  ``survey/config``, goes out now) and starts the timers;
* **deactivate** stops the timers and the publishers (subscriptions keep listening, so the
  node is current when it is activated again);
* **cleanup** (and shutdown) destroys every entity ``_allocate()`` made and drops its state;
  parameters keep their values, so a second configure starts where the first did.

``autostart`` (default true, read only) configures and activates at construction: ``ros2 run``
behaves as an unmanaged node, and a failing configure raises as the constructor did. With
``autostart: false`` the node waits, unconfigured, for ``<node>/change_state``
(``docs/nav2.md``).
"""

from __future__ import annotations

import traceback
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle.publisher import LifecyclePublisher
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy

__all__ = ["HeldPublisher", "ManagedNode"]

_ENTITY_LISTS = ("_publishers", "_subscriptions", "_timers", "_services", "_clients",
                 "_Node__waitables", "_guards")
_CALLBACK_LISTS = ("_pre_set_parameters_callbacks", "_on_set_parameters_callbacks",
                   "_post_set_parameters_callbacks")


class HeldPublisher(LifecyclePublisher):
    """A lifecycle publisher; a latched one keeps its last message from inactive time.

    Inactive, ``publish`` sends nothing (rclpy's LifecyclePublisher); for a
    ``TRANSIENT_LOCAL`` publisher the last message is held and sent on activation, so latched
    state (configuration, claims, plans) is there for late joiners once the node is active.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._held: Any = None

    def publish(self, msg: Any) -> None:
        """Publish if active; else hold a latched publisher's message for activation."""
        if self.is_activated:
            super().publish(msg)
        elif self.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            self._held = msg

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable, and send the held latched message."""
        ret = super().on_activate(state)
        held, self._held = self._held, None
        if held is not None:
            super().publish(held)
        return ret


class ManagedNode(LifecycleNode):
    """A lifecycle node whose subclass allocates in ``_allocate()`` (see the module docstring).

    Args:
        node_name: The node's name.
        **kwargs: Passed to ``rclpy.node.Node``.

    Raises:
        Exception: With ``autostart``, whatever ``_allocate()`` raised (e.g. ConfigError).
    """

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._configure_error: BaseException | None = None
        self._allocated: dict[str, Any] | None = None
        self.declare_parameter(
            "autostart", True, ParameterDescriptor(
                description="configure and activate at start, as an unmanaged node (ros2 run); "
                "false: wait unconfigured for <node>/change_state (nav2_lifecycle_manager)",
                read_only=True))
        if self.get_parameter("autostart").value:
            self.trigger_configure()
            if self._configure_error is not None:
                raise self._configure_error
            self.trigger_activate()

    @property
    def configured(self) -> bool:
        """Whether ``_allocate()`` has run (inactive or active)."""
        return self._allocated is not None

    def _allocate(self) -> None:
        """Build the node's parameters, entities and state (override)."""

    # Entities -------------------------------------------------------------------------

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        """A publisher made by ``_allocate()`` is a managed one (:class:`HeldPublisher`)."""
        if not getattr(self, "_allocating", False):  # rclpy's own (parameter events)
            return Node.create_publisher(self, *args, **kwargs)
        pub = Node.create_publisher(self, *args, publisher_class=HeldPublisher, **kwargs)
        self._managed_entities.add(pub)
        return pub

    def declare_parameter(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Declare, or after a cleanup keep, a parameter (its value survives re-configuring)."""
        if getattr(self, "_reconfiguring", False) and self.has_parameter(name):
            return self.get_parameter(name)
        return super().declare_parameter(name, *args, **kwargs)

    # Transitions ----------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Allocate: run ``_allocate()``; its timers wait for activation."""
        from stipp_contract.ros_io import unknown_parameter_overrides

        before = {name: list(getattr(self, name)) for name in _ENTITY_LISTS + _CALLBACK_LISTS}
        before["__dict__"] = list(vars(self))
        self._configure_error = None
        self._allocating = True
        try:
            self._allocate()
            self._allocated = before  # configured: the override check applies now
            unknown = unknown_parameter_overrides(self)
            if unknown:
                from stipp_planner.errors import ConfigError

                raise ConfigError(unknown)
        except Exception as exc:  # noqa: BLE001 - a failed transition, logged and undone
            self._configure_error = exc
            self._allocating = False
            self._allocated = before
            self._lifecycle_free()
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._allocating = False
        self._allocated = before
        for timer in self._lifecycle_new("_timers"):
            timer.cancel()
        self.get_logger().info("configured (inactive)")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish: enable the publishers and start the timers."""
        ret = super().on_activate(state)
        for timer in self._lifecycle_new("_timers"):
            timer.reset()
        self.get_logger().info("active")
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop: the timers and the publishers."""
        for timer in self._lifecycle_new("_timers"):
            timer.cancel()
        ret = super().on_deactivate(state)
        self.get_logger().info("inactive")
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Free: destroy what ``_allocate()`` made."""
        try:
            self._lifecycle_free()
        except Exception as exc:  # noqa: BLE001 - rclpy would swallow it silently
            self.get_logger().error(f"cleanup failed: {exc!r}\n{traceback.format_exc()}")
            return TransitionCallbackReturn.ERROR
        self.get_logger().info("cleaned up (unconfigured)")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Free, from any state."""
        if self.configured:
            self._lifecycle_free()
        return TransitionCallbackReturn.SUCCESS

    # Internals ------------------------------------------------------------------------

    def _lifecycle_new(self, name: str) -> list[Any]:
        if self._allocated is None:
            return []
        old = {id(e) for e in self._allocated[name]}
        return [e for e in getattr(self, name) if id(e) not in old]

    def _lifecycle_free(self) -> None:
        destroy = {"_publishers": self.destroy_publisher,
                   "_subscriptions": self.destroy_subscription, "_timers": self.destroy_timer,
                   "_services": self.destroy_service, "_clients": self.destroy_client,
                   "_guards": self.destroy_guard_condition}
        for name, fn in destroy.items():
            for entity in self._lifecycle_new(name):
                if name == "_publishers":
                    self._managed_entities.discard(entity)
                fn(entity)
        for waitable in self._lifecycle_new("_Node__waitables"):
            if hasattr(waitable, "destroy"):
                waitable.destroy()  # an ActionClient also removes itself from the node
            if waitable in self._Node__waitables:  # type: ignore[attr-defined]
                self.remove_waitable(waitable)
        for name in _CALLBACK_LISTS:
            kept = {id(c) for c in self._allocated[name]}  # type: ignore[index]
            setattr(self, name, [c for c in getattr(self, name) if id(c) in kept])
        keep = set(self._allocated["__dict__"])  # type: ignore[index]
        keep |= {"_allocated", "_allocating", "_reconfiguring", "_configure_error"}
        for attr in [a for a in vars(self) if a not in keep]:
            delattr(self, attr)
        self._allocated = None
        self._reconfiguring = True
