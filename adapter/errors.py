"""One exception tree for the motion side of the project (adapter/)."""


class AdapterError(Exception):
    """Root of every error raised by adapter/."""


class MotionError(AdapterError):
    """A skeleton or motion is inconsistent (shapes, parents, NaNs where not allowed)."""


class BVHError(MotionError):
    """A BVH file is malformed; the message names the file and line."""


class ASFError(MotionError):
    """An ASF/AMC file is malformed; the message names the file and line."""


class RolesError(AdapterError):
    """A skeleton lacks joints the method needs; the message lists the missing roles."""


class MappingError(AdapterError):
    """Control points cannot define a mapping (degenerate, duplicate, too few)."""


class ConfigError(AdapterError):
    """An adapter configuration value is out of range or unknown."""
