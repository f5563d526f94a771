"""An executor that runs one callback group in the spinning thread and the rest in a pool.

rclpy's MultiThreadedExecutor hands every callback to a worker thread. With the gait node's
100-200 Hz inputs that hand-off made an idle node use 56% of a core; inline, 21%
(bench/bench_gait_node_cpu.py). The inputs and the timer only store and poll, so they run
inline; requests that block (a steer goal runs for minutes) still get worker threads.
"""
from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from rclpy.callback_groups import CallbackGroup
from rclpy.context import Context
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    TimeoutException,
)
from rclpy.task import Future


class InlineGroupExecutor(Executor):
    """Runs ``inline``'s callbacks in the spinning thread, every other one in worker threads."""

    def __init__(self, inline: CallbackGroup, num_threads: int = 4, *,
                 context: Context | None = None) -> None:
        super().__init__(context=context)
        self._inline = inline
        self._pool = ThreadPoolExecutor(num_threads, thread_name_prefix='gait_worker')
        self._running: list[Future] = []

    def _spin_once_impl(self, timeout_sec: float | None = None,
                        wait_condition: Callable[[], bool] = lambda: False) -> None:
        try:
            handler, entity, _node = self.wait_for_ready_callbacks(timeout_sec, None,
                                                                   wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        if entity is not None and entity.callback_group is self._inline:
            handler()
            handler.result()  # raise what the callback raised
            return
        self._pool.submit(handler)
        self._running.append(handler)
        for task in [t for t in self._running if t.done()]:
            self._running.remove(task)
            task.result()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Execute one callback, or wait up to ``timeout_sec`` for one."""
        self._spin_once_impl(timeout_sec)

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: float | None = None) -> None:
        """Execute one callback, or wait until ``future`` is done or the timeout passes."""
        future.add_done_callback(lambda _f: self.wake())
        self._spin_once_impl(timeout_sec, future.done)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop spinning; let running worker callbacks finish in the background."""
        done = super().shutdown(timeout_sec)
        self._pool.shutdown(wait=False)
        return done
