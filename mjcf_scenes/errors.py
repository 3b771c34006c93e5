"""One exception type for the scene side."""


class SceneError(Exception):
    """A scene or scene pair is malformed; the message names the file and element."""
