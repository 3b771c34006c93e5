"""Plots of a tuning study: history.png (objective vs trial, parameter importances) and pareto.png.

history.png: one panel per objective with every COMPLETE trial's value against its number
(feasible dots, infeasible crosses), the best feasible value so far as a step line and the paper
defaults' (base config's) value as a dashed line; a last panel with the parameters' importances
per objective (Optuna's PED-ANOVA, fraction of the objective's variation among the good trials).
pareto.png (several objectives): each pair of objectives as a scatter of the feasible and
infeasible trials with the Pareto front joined and the chosen trial starred.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from pathlib import Path

from bench.reports.plots import _label, _plt
from bench.studies.optimize import TrialRecord


def _finite(records: list[TrialRecord], i: int) -> list[tuple[TrialRecord, float]]:
    return [(r, r.values[i]) for r in records if r.state == "COMPLETE" and r.values is not None
            and math.isfinite(r.values[i])]


def history(records: list[TrialRecord], names: tuple[str, ...], directions: tuple[str, ...],
            importances: dict[str, dict[str, float]], path: str | Path,
            baseline: tuple[float, ...] | None = None, best: TrialRecord | None = None,
            title: str = "") -> Path:
    """history.png of the study (see the module docstring); ``title``: what the study is."""
    plt = _plt()
    n = len(names) + 1
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 3.8), squeeze=False)
    for i, (name, d) in enumerate(zip(names, directions, strict=True)):
        ax = axes[0][i]
        label, k = ("J (weighted objective)", 1.0) if name == "J" else _label(name)[:2]
        pts = [(r, k * v) for r, v in _finite(records, i)]
        feas = [(r.number, v) for r, v in pts if r.feasible]
        infeas = [(r.number, v) for r, v in pts if not r.feasible]
        if feas:
            ax.plot(*zip(*feas, strict=True), "o", color="tab:blue", ms=4, label="feasible")
            run, xs, ys = None, [], []
            for num, v in sorted(feas):
                run = v if run is None else (min(run, v) if d == "minimize" else max(run, v))
                xs.append(num)
                ys.append(run)
            ax.step(xs, ys, where="post", color="tab:blue", lw=1.2, label="best so far")
        if infeas:
            ax.plot(*zip(*infeas, strict=True), "x", color="tab:red", ms=5,
                    label="infeasible (gates)")
        if baseline is not None and math.isfinite(baseline[i]):
            ax.axhline(k * baseline[i], color="0.4", ls="--", lw=1, label="base config")
        if best is not None and best.values is not None and math.isfinite(best.values[i]):
            ax.plot([best.number], [k * best.values[i]], "*", color="tab:orange", ms=12,
                    label=f"chosen (#{best.number})")
        if not pts:
            ax.text(0.5, 0.5, "n/a (no complete trial with a value)", ha="center", va="center",
                    transform=ax.transAxes)
        ax.set_xlabel("trial")
        ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
        ax.set_ylabel(f"{label} ({'lower' if d == 'minimize' else 'higher'} is better)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    n_done = sum(1 for r in records if r.state == "COMPLETE")
    _importance_panel(axes[0][-1], importances, n_done)
    if title:
        fig.suptitle("\n".join(textwrap.wrap(title, int(4.6 * n * 72 / (9 * 0.55)))), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _importance_panel(ax, importances: dict[str, dict[str, float]], n_done: int) -> None:
    params = sorted({p for imp in importances.values() for p in imp})
    ax.set_title(f"parameter importance (PED-ANOVA, {n_done} trials)", fontsize=10)
    if not params:
        ax.text(0.5, 0.5, "n/a (too few complete trials)", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_axis_off()
        return
    k = len(importances)
    h = 0.8 / k
    for j, (name, imp) in enumerate(importances.items()):
        ys = [i + (j - (k - 1) / 2) * h for i in range(len(params))]
        ax.barh(ys, [imp.get(p, 0.0) for p in params], height=h, label=name)
    ax.set_yticks(range(len(params)), params)
    ax.set_xlabel("importance (fraction)")
    ax.set_xlim(0, 1)
    ax.grid(alpha=0.3, axis="x")
    if k > 1:
        ax.legend(fontsize=7)


def pareto(records: list[TrialRecord], front: list[TrialRecord], names: tuple[str, ...],
           best: TrialRecord | None, path: str | Path, title: str = "") -> Path:
    """pareto.png: every pair of objectives (see the module docstring)."""
    plt = _plt()
    pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.8 * len(pairs), 4.2), squeeze=False)
    done = [r for r in records if r.state == "COMPLETE" and r.values is not None
            and all(math.isfinite(v) for v in r.values)]
    scale = [_label(n)[1] for n in names]
    for ax, (i, j) in zip(axes[0], pairs, strict=True):
        ki, kj = scale[i], scale[j]
        for feas, style, label in ((True, dict(marker="o", color="tab:blue", ms=4), "feasible"),
                                   (False, dict(marker="x", color="tab:red", ms=5),
                                    "infeasible")):
            pts = [(ki * r.values[i], kj * r.values[j]) for r in done if r.feasible == feas]
            if pts:
                ax.plot(*zip(*pts, strict=True), ls="none", label=label, **style)
        fr = sorted((ki * r.values[i], kj * r.values[j]) for r in front
                    if all(math.isfinite(v) for v in r.values))
        if fr:
            ax.plot(*zip(*fr, strict=True), "-", color="tab:orange", lw=1.2, label="Pareto front")
        if best is not None and best.values is not None:
            ax.plot([ki * best.values[i]], [kj * best.values[j]], "*", color="tab:orange", ms=14,
                    label=f"chosen (#{best.number})")
        ax.set_xlabel(_label(names[i])[0])
        ax.set_ylabel(_label(names[j])[0])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    head = "trials and the Pareto front (front over all objectives)"
    fig.suptitle("\n".join(textwrap.wrap(f"{head}; {title}" if title else head,
                                          int(4.8 * len(pairs) * 72 / (9 * 0.55)))), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
