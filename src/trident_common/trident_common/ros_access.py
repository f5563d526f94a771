"""Who can reach the robot's nodes: the ROS environment a bringup or launch gives them (pure).

By default the Trident nodes talk over the laptop's loopback only
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``): another host on the lab's ROS domain then sees
none of them, so it can neither publish ``trident/gait_pulse`` to the robot nor call
``trident/enable``. ``discovery_range`` widens that (``SUBNET``: the stock ROS behaviour),
``static_peers`` adds named machines (``ROS_STATIC_PEERS``: a second lab computer), and
``enclave`` turns on SROS2 (DDS security, where the middleware is built with it) with the
keystore's enclave. docs/contract.md#who-can-command-the-robot.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import os
import pathlib
import re

DISCOVERY_RANGES = ('LOCALHOST', 'SUBNET', 'OFF', 'SYSTEM_DEFAULT')
DEFAULT_RANGE = 'LOCALHOST'
_PEER = re.compile(r'^[A-Za-z0-9.:_%\[\]-]+$')  # a host name, IPv4 or IPv6 address


class AccessError(ValueError):
    """A discovery range, peer list, enclave or keystore is unusable; the message names it."""


@dataclass(frozen=True)
class AccessArgument:
    """A launch argument (and bringup flag) of the ROS access: name, default, description."""

    name: str
    default: str
    description: str


ACCESS_ARGUMENTS = (
    AccessArgument('discovery_range', DEFAULT_RANGE,
                   'ROS_AUTOMATIC_DISCOVERY_RANGE of the nodes: LOCALHOST (only this computer '
                   'can reach them), SUBNET (any host on the ROS domain), OFF or SYSTEM_DEFAULT'),
    AccessArgument('static_peers', '',
                   "ROS_STATIC_PEERS of the nodes: ';'-separated hosts that may reach them "
                   "beside the discovery range (e.g. the lab's Vicon computer)"),
    AccessArgument('enclave', '',
                   'SROS2 enclave of the nodes (e.g. /trident): DDS security on, Enforce; needs '
                   'a middleware built with security and the keystore'),
    AccessArgument('keystore', '',
                   'SROS2 keystore directory (default: ROS_SECURITY_KEYSTORE of the '
                   'environment); used with enclave'),
)


@dataclass(frozen=True)
class Access:
    """Who can reach the nodes, parsed and checked."""

    discovery_range: str = DEFAULT_RANGE
    static_peers: tuple[str, ...] = ()
    enclave: str = ''
    keystore: str = ''

    @classmethod
    def from_strings(cls, values: Mapping[str, str],
                     environ: Mapping[str, str] | None = None) -> Access:
        """Parse the access arguments (missing ones take their defaults).

        :param environ: where a keystore not given is looked up (default ``os.environ``).
        :raises AccessError: naming the argument and what is allowed.
        """
        environ = os.environ if environ is None else environ
        merged = {a.name: a.default for a in ACCESS_ARGUMENTS} | {
            k: v for k, v in values.items() if k in {a.name for a in ACCESS_ARGUMENTS}}
        scope = merged['discovery_range'].strip().upper()
        if scope not in DISCOVERY_RANGES:
            raise AccessError(f'discovery_range {merged["discovery_range"]!r}: use one of '
                              f'{", ".join(DISCOVERY_RANGES)}')
        peers = tuple(p.strip() for p in merged['static_peers'].split(';') if p.strip())
        for peer in peers:
            if not _PEER.match(peer):
                raise AccessError(f'static_peers: {peer!r} is not a host name or address '
                                  "(separate hosts with ';')")
        if peers and scope == 'OFF':
            raise AccessError('static_peers with discovery_range OFF: OFF turns discovery off, '
                              'the peers too; use LOCALHOST')
        enclave = merged['enclave'].strip()
        keystore = merged['keystore'].strip() or (
            environ.get('ROS_SECURITY_KEYSTORE', '') if enclave else '')
        if enclave:
            if not enclave.startswith('/'):
                raise AccessError(f'enclave {enclave!r}: an enclave path starts with / '
                                  '(e.g. /trident)')
            if not keystore:
                raise AccessError(f'enclave {enclave}: no keystore (give keystore:=DIR or set '
                                  'ROS_SECURITY_KEYSTORE)')
            where = pathlib.Path(keystore, 'enclaves', enclave.lstrip('/'))
            if not where.is_dir():
                raise AccessError(f'enclave {enclave}: not in the keystore {keystore} (make it '
                                  f'with: ros2 security create_enclave {keystore} {enclave})')
        return cls(scope, peers, enclave, keystore)

    def environment(self) -> dict[str, str]:
        """Return the environment variables the nodes get (to set over the inherited ones)."""
        env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': self.discovery_range}
        if self.static_peers:  # none given: a ROS_STATIC_PEERS of the shell stays
            env['ROS_STATIC_PEERS'] = ';'.join(self.static_peers)
        if self.enclave:
            env.update(ROS_SECURITY_ENABLE='true', ROS_SECURITY_STRATEGY='Enforce',
                       ROS_SECURITY_KEYSTORE=self.keystore,
                       ROS_SECURITY_ENCLAVE_OVERRIDE=self.enclave)
        return env


def ros_environment(values: Mapping[str, str], base: Mapping[str, str] | None = None
                    ) -> dict[str, str]:
    """Return ``base`` (default ``os.environ``) with the access arguments ``values`` applied.

    :raises AccessError: as :meth:`Access.from_strings`.
    """
    base = os.environ if base is None else base
    return {**base, **Access.from_strings(values, base).environment()}
