"""Which numba kernels of the per-frame path still have to be compiled on this machine.

Every kernel is compiled with ``cache=True``: the first run on a machine (or after its source
changed) compiles it, ~30 s in all, and later runs load it from the cache in milliseconds. The CLI
asks this module first so it can say so instead of sitting silent. Nothing is printed here.
"""

from __future__ import annotations

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import adapter

__all__ = ["kernels_to_compile"]


def _dispatchers() -> list[CPUDispatcher]:
    """The numba dispatchers defined at module level in any adapter module, except the ones
    inlined into others (``inline="always"``: they never get a cache entry of their own)."""
    out: list[CPUDispatcher] = []
    for info in pkgutil.walk_packages(adapter.__path__, "adapter."):
        mod = importlib.import_module(info.name)
        out += [v for k, v in vars(mod).items()
                if isinstance(v, CPUDispatcher) and v.__module__ == info.name and k == v.__name__
                and v.targetoptions.get("inline") != "always"]
    return out


def kernels_to_compile() -> list[str]:
    """Names (``module.function``) of cached kernels with no valid cache entry yet: an index file
    that is missing, unreadable or stamped for another source version counts as not cached."""
    names = []
    for d in _dispatchers():
        cache = getattr(d, "_cache", None)
        try:
            cached = bool(cache._cache_file._load_index())  # numba's own staleness check
        except Exception:  # noqa: BLE001 - any doubt means "will compile"
            cached = False
        if not cached:
            names.append(f"{d.__module__}.{d.__name__}")
    return names
