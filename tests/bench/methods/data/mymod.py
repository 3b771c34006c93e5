"""Example plugin (docs/METHODS.md): the user's pose, its root moved by the pair's floor map F_P.

``--method mymod:factory`` with this folder on PYTHONPATH. No solver: the avatar walks the mapped
path with the user's joint rotations, so it shows the protocol, not a good method.
"""

import numpy as np

from adapter.mapping.space import SpaceMapping


class FloorCopy:
    def __init__(self, pair, skeleton, roles, config):
        self.mapping = SpaceMapping.from_pair(pair, method="tps")  # F_P: xy mapped, height kept

    def reset(self):
        pass  # no state between frames

    def step(self, frame):
        root = np.asarray(self.mapping.floor.map(frame.root_pos[None]), float)[0]
        return type(frame)(root, frame.rotations)  # a Frame qualifies as a result


def factory(pair, skeleton, roles, config):
    return FloorCopy(pair, skeleton, roles, config)
