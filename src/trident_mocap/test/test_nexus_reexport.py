"""trident_mocap.nexus keeps its public API: the same objects as trident_common.nexus."""
from __future__ import annotations

from trident_common import nexus as common_nexus
from trident_mocap import nexus


def test_trident_mocap_nexus_re_exports_the_common_reader():
    for name in nexus.__all__:
        assert getattr(nexus, name) is getattr(common_nexus, name), name
    public = {n for n in vars(common_nexus) if not n.startswith('_') and n.upper() != n
              and getattr(getattr(common_nexus, n), '__module__', None) == common_nexus.__name__}
    assert public <= set(nexus.__all__), sorted(public - set(nexus.__all__))
