"""Plugins whose per-frame cost is known, to tell wall time from CPU time (tests)."""

import time


class _Copy:
    def __init__(self, pair, skeleton, roles, config):
        pass

    def reset(self):
        pass


class Sleeps(_Copy):
    """Waits 15 ms per frame without using the CPU (as a descheduled step does)."""

    def step(self, frame):
        time.sleep(0.015)
        return frame


class Spins(_Copy):
    """Uses 3 ms of CPU per frame."""

    def step(self, frame):
        c0 = time.process_time()
        while time.process_time() - c0 < 0.003:
            pass
        return frame
