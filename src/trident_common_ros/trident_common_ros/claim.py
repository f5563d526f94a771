"""Publish a backend node's latched claim on its namespace.

The claim (:class:`trident_common.claim.BackendClaim`, JSON in a ``std_msgs/String``) goes on
the relative ``trident/backend`` once, latched, so a bringup's probe created before or after
the node receives it. Its token is the node's ``backend_token`` parameter, which bringup sets;
empty (``ros2 run``, ``ros2 launch``) means the node makes
one up (docs/contract.md#one-backend-per-namespace).
"""
from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import String

from trident_common import names
from trident_common.claim import BackendClaim, ClaimError, new_token
from trident_common_ros import qos
from trident_common_ros.parameters import parameter_error

TOKEN_PARAMETER = ('backend_token', '', ParameterDescriptor(
    description="token of this backend's claim on its namespace (trident/backend); bringup "
    'sets it to tell its own backend from another; empty = make one up', read_only=True))


def publish_claim(node: Node) -> tuple[BackendClaim, Publisher]:
    """Publish ``node``'s claim (:data:`TOKEN_PARAMETER` declared); return it and its publisher.

    :raises ParameterError: for a ``backend_token`` that is not a token.
    """
    token = node.get_parameter(TOKEN_PARAMETER[0]).value or new_token()
    try:
        claim = BackendClaim.here(token, node.get_fully_qualified_name())
    except ClaimError as err:
        raise parameter_error(node, TOKEN_PARAMETER[0], str(err)) from None
    publisher = node.create_publisher(String, names.BACKEND_CLAIM, qos.LATCHED)
    publisher.publish(String(data=claim.to_json()))
    return claim, publisher
