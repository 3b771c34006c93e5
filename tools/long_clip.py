"""Write a long BVH clip for memory measurements: a clip's motion lines played forward and back.

``python tools/long_clip.py IN.bvh OUT.bvh [PASSES]``: the header of IN, then its motion lines
forward, backward, forward, ... PASSES times (default 17: CMU 13_10 -> 40,749 frames, 52 MB, the
clip of issue 17's ``adapt`` peak-memory figure). Streamed line by line: the output is never held
in memory.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path


def long_clip(src: str | Path, dst: str | Path, passes: int = 17) -> int:
    """Write ``dst``; returns its frame count (passes x the source's frames)."""
    lines = Path(src).read_text().splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if s.strip().upper() == "MOTION")
    header, frames_line, time_line = lines[:k + 1], lines[k + 1], lines[k + 2]
    rows = [s if s.endswith("\n") else s + "\n" for s in lines[k + 3:] if s.strip()]
    n = passes * len(rows)
    with open(dst, "w") as f:
        f.writelines(header)
        f.write(re.sub(r"\d+", str(n), frames_line, count=1))
        f.write(time_line)
        for p in range(passes):
            f.writelines(rows if p % 2 == 0 else rows[::-1])
    return n


if __name__ == "__main__":
    a = sys.argv[1:]
    print(long_clip(a[0], a[1], int(a[2]) if len(a) > 2 else 17), "frames")
