"""Methods on the bench: one registry of names (built-ins and plugins), the protocol, the runner.

``--method NAME`` (an ``avatar_adapt.methods`` entry point: tps, affine, naive, mink, or an
installed plugin's) or ``--method MODULE:NAME``; see docs/METHODS.md.
"""

from bench.methods.registry import (
    DEFAULT_METHODS,
    ENTRY_POINT_GROUP,
    MethodError,
    MethodRef,
    add_method_arguments,
    available,
    load_factory,
    method_help,
    methods_from_args,
    parse_method,
    parse_method_list,
    registered,
)
from bench.methods.runner import FAULT_FLAGS, MethodFrame, MethodRun, fault_exit_code, run_method

__all__ = [
    "DEFAULT_METHODS", "ENTRY_POINT_GROUP", "FAULT_FLAGS", "MethodError", "MethodFrame",
    "MethodRef", "MethodRun", "add_method_arguments", "available", "fault_exit_code", "load_factory",
    "method_help", "parse_method",
    "methods_from_args", "parse_method_list", "registered", "run_method",
]
