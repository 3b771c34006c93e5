"""The built-in methods ``tps``, ``affine`` and ``naive``: the paper's adapter under each mapping.

Registered as entry points of ``avatar_adapt.methods`` in pyproject.toml like any plugin. Each
factory is ``NAME(pair, skeleton, roles, config)`` and returns an :class:`adapter.Adapter` whose
``step`` returns an ``AvatarFrame`` (root_pos, rotations, and the diagnostics fields the bench
reads: closest_object, importance, targets_P, targets_O, flags).
"""

from __future__ import annotations

from typing import Any

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.motion.skeleton import Skeleton


def _adapter_factory(mapping: str):
    def factory(pair: Any, skeleton: Skeleton, roles: Any, config: AdapterConfig | None = None
                ) -> Adapter:
        return Adapter(pair, skeleton, roles, (config or AdapterConfig()).replace(method=mapping))

    factory.__name__ = factory.__qualname__ = mapping
    factory.__doc__ = f"The paper's adapter (Secs. 5-8) with the {mapping!r} environment mapping."
    return factory


tps = _adapter_factory("tps")
affine = _adapter_factory("affine")
naive = _adapter_factory("naive")
