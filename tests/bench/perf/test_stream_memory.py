"""bench.perf.stream_memory: the report's structure and its arithmetic (perf measures time)."""

from __future__ import annotations

import math

from adapter.motion.bvh import read_bvh
from bench.perf.stream_memory import first_step, rss_mb, stream_rss_growth
from tests.adapter.rooms import make_pair


def test_first_step_and_stream_report(cmu_dir) -> None:
    walk = read_bvh(cmu_dir / "07_01.bvh").drop_first().slice(0, 40)
    pair = make_pair({}, room_scale=1.1)
    fs = first_step(walk, pair)
    assert set(fs) == {"adapter_construct_ms", "first_step_ms", "first_step_cpu_ms",
                       "second_step_ms"}
    assert all(v > 0 and math.isfinite(v) for v in fs.values())
    st = stream_rss_growth(walk, pair, frames=120, progress=False)
    assert st["stream_frames"] == 120
    assert st["stream_rss_before_mb"] > 0 and st["stream_rss_after_mb"] > 0
    assert math.isclose(st["stream_rss_growth_mb"],
                        st["stream_rss_after_mb"] - st["stream_rss_before_mb"])
    for k in ("stream_ms", "stream_cpu_ms"):  # latency over the stream: consistent statistics
        med, p99 = st[f"{k}_median"], st[f"{k}_p99"]
        assert 0 < med <= p99 and math.isclose(st[f"{k}_p99_over_median"], p99 / med)
    assert rss_mb() > 10  # a Python process with numpy holds more than 10 MB
