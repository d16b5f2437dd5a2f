"""A subscription that hands its callback the middleware's message info under every rclpy executor.

rclpy 7.1's EventsExecutor calls a subscription's callback with the message only, also when the callback asks for
the :class:`rclpy.subscription.MessageInfo` (a ``(msg, info)`` callback then fails with ``SystemError``).  It does
run :class:`rclpy.waitable.Waitable` s that hold subscriptions: it registers the subscription's "new message"
event and calls the Waitable's ``is_ready`` / ``take_data`` / ``execute`` for each event, as the wait-set executors
(SingleThreadedExecutor, MultiThreadedExecutor) do.  :class:`InfoSubscription` is such a Waitable: ``take_data``
takes every waiting message with rcl's ``take_message`` (which returns the message info: ``source_timestamp``, the
publisher's system clock at publication, ``received_timestamp``, sequence numbers) and notes the receive time on
the caller's clock at that moment; ``execute`` calls ``callback(msg, info, receive_ns)`` for each, in order.

The subscription is an rcl subscription like any other (the graph, ``count_subscribers`` and QoS matching see
it) with rclpy's default event handlers (a warning for a publisher with incompatible QoS or type); it is not in
``node.subscriptions``.  :meth:`InfoSubscription.destroy` removes it (``Node.destroy_node`` does not destroy
Waitables).
"""

from __future__ import annotations

from typing import Any, Callable

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type
from rclpy.waitable import NumberOfEntities, Waitable

__all__ = ["InfoSubscription", "MAX_TAKE"]

#: at most this many messages per take (the rest on the next wake-up: other callbacks run in between)
MAX_TAKE = 1000


class InfoSubscription(Waitable):
    """``callback(msg, info: dict, receive_ns: int)`` for every message on ``topic``; ``receive_ns`` is
    ``now_ns()`` when the message was taken from the middleware (``raw``: ``msg`` is the serialised bytes)."""

    def __init__(
        self,
        node: Node,
        msg_type: Any,
        topic: str,
        qos: QoSProfile,
        callback: Callable[[Any, dict, int], None],
        now_ns: Callable[[], int],
        *,
        raw: bool = False,
    ):
        super().__init__(node.default_callback_group)
        check_is_valid_msg_type(msg_type)  # also loads the type support
        with node.handle:
            self.handle = rclpy_implementation.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self.node = node
        self.msg_type = msg_type
        self.topic = topic
        self.qos_profile = qos
        self.raw = raw
        self.callback = callback
        self.now_ns = now_ns
        self._index: int | None = None
        self._ready = False
        self._destroyed = False
        self.event_handlers = SubscriptionEventCallbacks().create_event_handlers(
            node.default_callback_group, self.handle, topic
        )
        node.add_waitable(self)
        for handler in self.event_handlers:
            node.add_waitable(handler)

    # Waitable API (rclpy.waitable.Waitable)
    def __enter__(self):
        self.handle.__enter__()

    def __exit__(self, t, v, tb):
        self.handle.__exit__(t, v, tb)

    def get_num_entities(self) -> NumberOfEntities:
        return NumberOfEntities(1)  # one subscription

    def add_to_wait_set(self, wait_set) -> None:
        with self.handle:
            self._index = wait_set.add_subscription(self.handle)

    def is_ready(self, wait_set) -> bool:
        if self._index is not None and wait_set.is_ready("subscription", self._index):
            self._ready = True
        return self._ready

    def take_data(self) -> list[tuple[Any, dict, int]]:
        """Every waiting message (up to :data:`MAX_TAKE`) with its info and receive time (an event executor may
        call this once per message event: the later calls then find nothing and return an empty list)."""
        self._ready = False
        out: list[tuple[Any, dict, int]] = []
        if self._destroyed:
            return out
        with self.handle:
            while len(out) < MAX_TAKE:
                taken = self.handle.take_message(self.msg_type, self.raw)
                if taken is None:
                    break
                msg, info = taken
                out.append((msg, info, self.now_ns()))
        return out

    async def execute(self, taken_data) -> None:
        for msg, info, receive_ns in taken_data or ():
            self.callback(msg, info, receive_ns)

    # end of the Waitable API

    def get_publisher_count(self) -> int:
        with self.handle:
            return self.handle.get_publisher_count()

    def destroy(self) -> None:
        """Remove the subscription from its node and the middleware (idempotent)."""
        if self._destroyed:
            return
        self._destroyed = True
        for w in [self] + list(self.event_handlers):
            try:
                self.node.remove_waitable(w)
            except ValueError:  # already removed
                pass
        for handler in self.event_handlers:
            handler.destroy()
        self.handle.destroy_when_not_in_use()
