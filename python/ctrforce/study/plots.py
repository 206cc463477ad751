"""The study's plots (matplotlib, Agg): error vs noise, error over the workspace, observability
map, ranked layouts."""

from __future__ import annotations

import math

import numpy as np

from .spec import RANK_BY, StudyError
from .tasks import median_finite


def plots(result, out):
    """error_vs_noise.png, workspace.png, observability.png, layouts.png (the ones with data)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in result.runs if r["status"] == "ok"]
    written = []

    def save(fig, name):
        path = out / name
        try:
            fig.savefig(path, dpi=110)
        except OSError as e:
            raise StudyError(f"{path}: write failed ({e})") from None
        finally:
            plt.close(fig)
        written.append(path)

    if not ok:
        return written
    save(_error_vs_noise(plt, result.spec, ok), "error_vs_noise.png")
    # The maps show one layout (the best ranked when there are several): pooling layouts would
    # mix a good one's errors with a bad one's.
    s = result.spec
    layout = ",".join(f"{f:g}" for f in (result.ranking()[0]["layout"] if len(s.layouts) > 1 else s.layouts[0]))
    for name, fig in _maps(plt, s, ok, layout):
        save(fig, name)
    if len(s.layouts) > 1:
        save(_layouts(plt, s, result.ranking()), "layouts.png")
    return written


def _error_vs_noise(plt, s, ok):
    """The force error's median and IQR against the noise, per method and (up to 4) layouts."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    x = 1e3 * np.array(s.noise_levels)
    for k, (label, _, _) in enumerate(s.methods):
        for j, layout in enumerate(s.layouts[:4]):
            key = ",".join(f"{f:g}" for f in layout)
            q = np.array(
                [
                    np.nanpercentile(
                        [
                            r["force_error_pct"]
                            for r in ok
                            if r["method"] == label and r["layout"] == key and r["noise_rms_3d_m"] == n
                        ]
                        or [np.nan],
                        [25, 50, 75],
                    )
                    for n in s.noise_levels
                ]
            )
            name = label if len(s.layouts) == 1 else f"{label}, sensors {key}"
            ax.plot(x, q[:, 1], marker="o", color=f"C{k}", linestyle=["-", "--", ":", "-."][j], label=name)
            ax.fill_between(x, q[:, 0], q[:, 2], color=f"C{k}", alpha=0.12)
    ax.set_xlabel("tracker noise, mm RMS (3-D, per sensor)")
    ax.set_yscale("log")
    ax.set_ylabel("resultant force error, % (median, IQR)")
    ax.set_title(f"{s.name}: force error vs noise")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _maps(plt, s, ok, layout):
    """(file name, figure): the force error over the workspace (the first method) and the
    observability map (the first iekf method), for `layout`, median per configuration."""
    where = f"sensors at {layout}, median per configuration"
    first = s.methods[0][0]
    out = []
    per_cfg = {}
    for r in ok:
        if r["method"] == first and r["layout"] == layout:
            per_cfg.setdefault(r["configuration"], []).append(r)
    if per_cfg:
        tips = np.array([[g[0]["true_tip_x"], g[0]["true_tip_y"], g[0]["true_tip_z"]] for g in per_cfg.values()])
        ferr = np.array([median_finite([r["force_error_pct"] for r in g]) for g in per_cfg.values()])
        title = f"{s.name}\nforce error over the workspace ({first}, {where})"
        out.append(("workspace.png", _workspace(plt, tips, ferr, title, "force error, %", log=False)))
    iekf = [label for label, m, _ in s.methods if m == "iekf"]
    per = {}
    for r in ok:
        if iekf and r["method"] == iekf[0] and r["layout"] == layout and math.isfinite(r["identifiability"]):
            per.setdefault(r["configuration"], []).append(r)
    if per:
        tips = np.array([[g[0]["true_tip_x"], g[0]["true_tip_y"], g[0]["true_tip_z"]] for g in per.values()])
        ident = np.array([median_finite([r["identifiability"] for r in g]) for g in per.values()])
        title = f"{s.name}\nobservability map ({iekf[0]}, {where})"
        out.append(
            (
                "observability.png",
                _workspace(plt, tips, ident, title, "identifiability, 1/N (smallest singular value)", log=True),
            )
        )
    return out


def _layouts(plt, s, rank):
    """The sensor layouts ranked, best at the top (the first 30)."""
    col, what, _ = RANK_BY[s.rank_by]
    fig, ax = plt.subplots(figsize=(6.4, 0.8 + 0.32 * min(len(rank), 30)))
    shown = rank[:30]
    ax.barh([", ".join(f"{f:g}" for f in r["layout"]) for r in shown][::-1], [r[col] for r in shown][::-1], color="C0")
    ax.set_xlabel(what)
    ax.set_ylabel("layout (fractions of beta_1)")
    ax.set_title(f"{s.name}: sensor layouts, best at the top")
    fig.tight_layout()
    return fig


def _workspace(plt, tips, values, title, label, log):
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), layout="constrained")
    mm = 1e3 * tips
    norm = LogNorm() if log and np.all(values > 0) else None
    for ax, (a, b, names) in zip(axes, ((0, 2, "xz"), (1, 2, "yz"))):
        sc = ax.scatter(mm[:, a], mm[:, b], c=values, cmap="viridis", norm=norm, s=28)
        ax.set_xlabel(f"true tip {names[0]}, mm")
        ax.set_ylabel(f"true tip {names[1]}, mm")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.colorbar(sc, ax=axes, label=label)
    fig.suptitle(title)
    return fig
