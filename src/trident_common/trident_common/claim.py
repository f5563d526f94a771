"""A backend's claim on its namespace, and the check that settles who owns it (pure, no rclpy).

Every backend node (``sim_node``, ``driver_node``) publishes one latched claim on
``trident/backend``: a JSON object ``{"token", "node", "host", "pid", "started"}``. The token
tells a bringup its own backend from another's: the bringup generates it and passes it as the
node's ``backend_token`` parameter. :class:`ClaimCheck` turns the claims and the number of
``trident/enable`` servers seen by a probe into findings: while the check runs, any other
backend refuses the start; once it has settled, a claim seen later is ordered by
:func:`yields` (docs/contract.md#one-backend-per-namespace).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
import datetime
import enum
import json
import os
import re
import socket
import time
import uuid

_TOKEN = re.compile(r'[0-9A-Za-z_-]{1,64}')


class ClaimError(ValueError):
    """A claim message or a token that is not what a backend publishes; the text says why."""


# [s] a second server seen without a claim is refused after this, if its claim is not in by
# then (a backend that publishes none); the claim names the other backend's host and pid.
NAME_GRACE = 1.0


def new_token() -> str:
    """Return a fresh claim token (a uuid4 with dashes: ``-p`` never reads it as a number)."""
    return str(uuid.uuid4())


def check_token(token: str) -> str:
    """Return ``token`` if it is 1..64 letters, digits, '_' or '-'.

    :raises ClaimError: naming the token and the rule.
    """
    if not _TOKEN.fullmatch(token):
        raise ClaimError(f'backend token {token!r}: use 1 to 64 letters, digits, _ or -')
    return token


@dataclass(frozen=True)
class BackendClaim:
    """Who serves a namespace: the token, the node, its host and pid, and when it started."""

    token: str
    node: str  # fully qualified node name, e.g. /r1/sim_node
    host: str
    pid: int
    started: float  # [s] since the Unix epoch (wall clock: comparable across hosts)

    @classmethod
    def here(cls, token: str, node: str) -> BackendClaim:
        """Return the claim of a backend in this process, started now."""
        return cls(check_token(token), node, socket.gethostname(), os.getpid(), time.time())

    def to_json(self) -> str:
        """Return the claim as the JSON text of the ``trident/backend`` message."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> BackendClaim:
        """Parse the JSON text of a claim message.

        :raises ClaimError: naming the missing or wrong-typed field.
        """
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ClaimError(f'claim {text[:80]!r} is not JSON: {exc}') from None
        if not isinstance(data, dict):
            raise ClaimError(f'claim {text[:80]!r} is not a JSON object')
        kinds = {'token': str, 'node': str, 'host': str, 'pid': int, 'started': (int, float)}
        for key, kind in kinds.items():
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, kind):
                raise ClaimError(f'claim {text[:80]!r}: field {key!r} missing or not '
                                 f'{"a number" if key == "started" else kind.__name__}')
        return cls(check_token(data['token']), data['node'], data['host'], data['pid'],
                   float(data['started']))

    def describe(self) -> str:
        """Return e.g. ``/r1/sim_node on host lab2, pid 4242, started 12:03:04 UTC``."""
        at = datetime.datetime.fromtimestamp(self.started, datetime.UTC)
        return (f'{self.node} on host {self.host}, pid {self.pid}, started '
                f'{at:%Y-%m-%d %H:%M:%S} UTC')


def yields(claim: BackendClaim, other: BackendClaim) -> bool:
    """Return whether ``claim`` yields to ``other``: the newer one (later start) yields.

    Equal start times are ordered by token, so of two claims exactly one yields, and both
    sides, comparing the same two claims, agree which.
    """
    return (claim.started, claim.token) > (other.started, other.token)


class Action(enum.Enum):
    """What a finding of :class:`ClaimCheck` asks the bringup to do."""

    READY = 'ready'  # the check has settled: services of the namespace may be called
    BUSY = 'busy'  # another backend was seen during the check: refuse the start
    YIELD = 'yield'  # an older claim appeared after the check: ours yields
    WARN = 'warn'  # a newer backend appeared after the check: it must yield; we keep running


@dataclass(frozen=True)
class Finding:
    """One finding of the check, with the text to print."""

    action: Action
    text: str


class ClaimCheck:
    """Decide from the claims and server counts a probe sees whether our backend owns the name.

    :param token: our backend's token.
    :param where: the service and domain, for the texts (``/r1/trident/enable on
        ROS_DOMAIN_ID=7``).
    :param window: [s] after ``started`` before an absent other backend is believed absent.
    :param started: [s] monotonic time at which the probe was created.
    """

    def __init__(self, token: str, where: str, window: float, started: float) -> None:
        self.token = check_token(token)
        self.where = where
        self.window = window
        self.started = started
        self.claims: dict[str, BackendClaim] = {}
        self.settled = False
        self._reported: set[str] = set()
        self._extra_server = False  # a second server without a claim was reported
        self._second_seen: float | None = None  # [s] when a second server was first seen

    @property
    def own(self) -> BackendClaim | None:
        """Our backend's claim, once received."""
        return self.claims.get(self.token)

    def add(self, claim: BackendClaim) -> None:
        """Record a received claim (a backend publishes one; a repeat replaces it)."""
        self.claims[claim.token] = claim

    def foreign(self) -> list[BackendClaim]:
        """Return the other backends' claims, oldest first."""
        return sorted((c for t, c in self.claims.items() if t != self.token),
                      key=lambda c: (c.started, c.token))

    def findings(self, now: float, servers: int) -> list[Finding]:
        """Return what to do, given the monotonic time and the servers of the service now.

        Before settling: BUSY for a foreign claim or a second server; READY once our claim has
        arrived, our server is seen alone and ``window`` has passed; else nothing (wait).
        After: YIELD or WARN once per foreign claim (:func:`yields`), WARN once for a second
        server without a claim (taken as the newer: it was not there during the check).
        """
        if not self.settled:
            return self._checking(now, servers)
        out = []
        for other in self.foreign():
            if other.token in self._reported:
                continue
            self._reported.add(other.token)
            own = self.own
            if own is not None and yields(own, other):
                out.append(Finding(Action.YIELD, (
                    f'another Trident backend ({other.describe()}) claims {self.where} since '
                    f'before ours ({own.describe()}): ours is the newer and yields')))
            else:
                out.append(Finding(Action.WARN, (
                    f'another Trident backend ({other.describe()}) appeared on {self.where} '
                    'after ours: the newer one yields, so it must stop (its bringup does); '
                    'this one keeps running')))
        extra = servers >= 2 and len(self.foreign()) < servers - 1
        if extra and not self._extra_server:
            out.append(Finding(Action.WARN, (
                f'{servers} servers of {self.where} and no claim (yet) from the other one: a '
                'backend not started by bringup after ours? stop it; this one keeps running')))
        self._extra_server = extra
        return out

    def _checking(self, now: float, servers: int) -> list[Finding]:
        foreign = self.foreign()
        if servers >= 2 and not foreign:
            # The second server is often seen before its claim arrives: wait a little for
            # the claim, whose host and pid tell the user which backend to stop.
            if self._second_seen is None:
                self._second_seen = now
            if now - self._second_seen < NAME_GRACE:
                return []
        if foreign or servers >= 2:
            who = f' ({foreign[0].describe()})' if foreign else ''
            return [Finding(Action.BUSY, (
                f'another Trident backend{who} already serves {self.where}; stop it, or use '
                'another --namespace or ROS_DOMAIN_ID'))]
        if self.own is not None and servers == 1 and now - self.started >= self.window:
            self.settled = True
            self._reported.update(self.claims)
            return [Finding(Action.READY, f'no other backend on {self.where}')]
        return []
