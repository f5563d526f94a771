"""The recorder node: discovers topics, subscribes raw and hands bytes to the bag writer."""
from __future__ import annotations

from collections.abc import Callable
import dataclasses
import time

from rclpy.node import Node
from rclpy.subscription import Subscription

from trident_bringup.bagqos import recording_qos, to_bag_qos
from trident_bringup.msgclass import MessageClassError, message_class
from trident_bringup.recording import RecordError, RecordSession, TopicFilter

DISCOVERY_PERIOD = 0.2  # [s], how often the graph is scanned for new topics


class RecorderNode(Node):
    """Record matching topics into ``session``; nothing is deserialised on the hot path."""

    def __init__(self, session: RecordSession, topic_filter: TopicFilter,
                 discovery_period: float = DISCOVERY_PERIOD) -> None:
        super().__init__('trident_recorder')
        self._session = session
        self._filter = dataclasses.replace(topic_filter, namespace=self.get_namespace())
        self._subs: dict[int, Subscription] = {}
        self._topics: set[str] = set()
        self._skipped: set[str] = set()
        self._error_reported = False
        self._timer = self.create_timer(discovery_period, self._discover)

    @property
    def topics(self) -> set[str]:
        """Topics being recorded."""
        return set(self._topics)

    def _discover(self) -> None:
        if self._session.error and not self._error_reported:
            self._error_reported = True
            self.get_logger().error(f'{self._session.error}; the bag so far can be repaired '
                                    f'with: record --recover {self._session.path}')
        for topic, types in self.get_topic_names_and_types():
            if topic in self._topics or topic in self._skipped or not self._filter.matches(topic):
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue  # subscribers only: wait for a publisher, whose QoS we record
            if len(types) != 1:
                self.get_logger().error(f'not recording {topic}: several types {types}')
                self._skipped.add(topic)
                continue
            self._subscribe(topic, types[0], offered)

    def _subscribe(self, topic: str, msgtype: str, offered: list) -> None:
        try:
            msg_class = message_class(msgtype)
            handle = self._session.add_topic(topic, msgtype, [to_bag_qos(q) for q in offered])
        except (MessageClassError, RecordError) as exc:
            self.get_logger().error(f'not recording {topic}: {exc}')
            self._skipped.add(topic)
            return
        self._subs[handle] = self.create_subscription(
            msg_class, topic, self._drainer(handle), recording_qos(offered), raw=True)
        self._topics.add(topic)
        self.get_logger().info(f'recording {topic} [{msgtype}]')

    def _drainer(self, handle: int) -> Callable[[bytes], None]:
        put = self._session.put

        def on_message(data: bytes) -> None:
            # One executor dispatch per message costs ~100 us in Python: take every message
            # already waiting in the same callback instead, still as raw bytes.
            put(handle, time.time_ns(), data)
            sub = self._subs[handle]
            with sub.handle:
                take = sub.handle.take_message
                while (taken := take(sub.msg_type, True)) is not None:
                    put(handle, time.time_ns(), taken[0])

        return on_message
