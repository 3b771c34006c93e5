"""A plugin whose module cannot be imported (a dependency it names is missing)."""

import avatar_adapt_no_such_dependency  # noqa: F401


def factory(pair, skeleton, roles, config):
    raise AssertionError("never reached")
