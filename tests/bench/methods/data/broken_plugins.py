"""Plugins that break the protocol on purpose, one way each, at known frames (tests)."""

import numpy as np


class _Copy:
    """The user's own pose in the remote room, with a planted fault at frames BAD."""

    BAD = range(5, 8)

    def __init__(self, pair, skeleton, roles, config):
        self.J = skeleton.n_joints
        self.i = -1

    def reset(self):
        self.i = -1

    def step(self, frame):
        self.i += 1
        if self.i in self.BAD:
            return self.fault(frame)
        return frame

    def fault(self, frame):
        raise NotImplementedError


class Raises(_Copy):
    def fault(self, frame):
        raise ValueError("planted failure")


class WrongShape(_Copy):
    def fault(self, frame):
        return type(frame)(frame.root_pos, frame.rotations[:-1])


class NonFinite(_Copy):
    def fault(self, frame):
        return type(frame)(np.full(3, np.nan), frame.rotations)


def raises(pair, skeleton, roles, config):
    return Raises(pair, skeleton, roles, config)


def wrong_shape(pair, skeleton, roles, config):
    return WrongShape(pair, skeleton, roles, config)


def nan(pair, skeleton, roles, config):
    return NonFinite(pair, skeleton, roles, config)
