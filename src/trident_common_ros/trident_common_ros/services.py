"""Service calls that survive a lost reply.

Fast DDS can drop the reply to a request that reached the server early in discovery: its
``send_response`` waits 100 ms for the client's reply reader to be matched, and sends
nothing when the server has not yet registered the client at all (ros2/rmw_fastrtps#390 and
#467). ``wait_for_service`` only sees the client's half of the match. A loaded machine widens
the window: in a CI run the driver logged "motors enabled" one second after the request, and
the tool that asked waited 40 s for a reply that never came.

An idempotent request is therefore sent again when no reply came within an attempt period,
which doubles each time; the first reply to any copy is the answer. Requests that are not
idempotent must not use this (or must make the repeat harmless, as
:func:`trident_bringup.lifecycle.change_state` does by asking the node's state).
"""
from __future__ import annotations

from collections.abc import Callable
import time

from rclpy.client import Client
from rclpy.task import Future

SpinUntil = Callable[[Callable[[], bool], float], object]
FIRST_ATTEMPT = 2.0  # [s] the driver's enable takes up to ~2 s (handshake, 3 ACK attempts)


def executor_spinner(executor: object) -> SpinUntil:
    """Return a ``spin_until(done, timeout)`` that spins ``executor`` in short steps."""
    def spin_until(done: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not done() and (left := end - time.monotonic()) > 0.0:
            executor.spin_once(timeout_sec=min(left, 0.05))
        return bool(done())
    return spin_until


def call_idempotent(client: Client, request: object, spin_until: SpinUntil, timeout: float,
                    first_attempt: float = FIRST_ATTEMPT) -> object | None:
    """Send ``request`` until a reply arrives or ``timeout`` [s] passes; None if none came.

    ``spin_until(done, seconds)`` runs the client's executor; copies still unanswered at the
    end are dropped from the client's pending requests.
    """
    end = time.monotonic() + timeout
    attempt = first_attempt
    futures: list[Future] = []

    def answered() -> bool:
        return any(f.done() for f in futures)

    try:
        while True:
            futures.append(client.call_async(request))
            spin_until(answered, max(min(attempt, end - time.monotonic()), 0.0))
            reply = next((f for f in futures if f.done()), None)
            if reply is not None:
                return reply.result()
            if time.monotonic() >= end:
                return None
            attempt *= 2.0
    finally:
        for future in futures:
            if not future.done():
                client.remove_pending_request(future)
