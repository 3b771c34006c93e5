"""The key metrics of one run as a text table (demo, adapt, corpus): which, in what unit, how printed."""

from __future__ import annotations

KEY_METRICS = (
    ("penetration_furniture_max_m", "furniture pen. max (m)", "{:.3f}"),
    ("penetration_floor_max_m", "floor pen. max (m)", "{:.3f}"),
    ("float_mean_m", "float mean (m)", "{:.3f}"),
    ("skate_mm", "skate (mm)", "{:.2f}"),
    ("skate_ratio", "skate ratio", "{:.3f}"),
    ("contact_recall", "contact recall", "{:.2f}"),
    ("contact_precision", "contact precision", "{:.2f}"),
    ("contact_error_mean_m", "contact error (m)", "{:.3f}"),
    ("locomotion_collision_frames", "locomotion collisions (frames)", "{:.0f}"),
    ("jerk_mean", "jerk mean (m/s^3)", "{:.1f}"),
    ("step_length_mean_m", "step length (m)", "{:.3f}"),
    ("root_force_p95", "root residual force p95 (N/kg)", "{:.2f}"),
)


def format_table(results: dict[str, dict]) -> str:
    """Key metrics as a text table: one column per method, plus the user's own reference."""
    names = list(results)
    first = results[names[0]]
    head = ["metric", "user", *names]
    rows = []
    for key, label, fmt in KEY_METRICS:
        def cell(block, key=key, fmt=fmt):
            v = block.get(key)
            return "-" if v is None or (isinstance(v, float) and v != v) else fmt.format(v)

        rows.append([label, cell(first["user"]), *(cell(results[n]["avatar"]) for n in names)])
    rows.append(["adapter ms/frame (median)", "", *(f"{results[n]['adapter_ms_median']:.3f}"
                                                    for n in names)])
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head))]
    lines = [
        "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                  for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in [head, *rows]
    ]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)
