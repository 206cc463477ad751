"""Plotting helpers for notebooks and the report (matplotlib; pass an Axes or get a new figure).

Every function takes numpy arrays in SI units and returns the matplotlib Figure.
"""

from __future__ import annotations

import numpy as np


def _axes(ax=None, projection=None):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig = plt.figure(figsize=(6.4, 4.2))
    return fig, fig.add_subplot(111, projection=projection)


def error_along_backbone(fraction, errors, ax=None, title="", label="", color="C0"):
    """Mean and spread (min-max band, +-1 std over the samples) of position errors along the
    backbone; call again on the same ``ax`` with another ``label`` and ``color`` to compare.

    fraction: (M,) arc length / beta_1; errors: (N_samples, M) distances in m.
    """
    fig, ax = _axes(ax)
    mm = 1e3 * np.asarray(errors)
    mean, std = mm.mean(axis=0), mm.std(axis=0)
    name = f"{label}: " if label else ""
    ax.fill_between(fraction, mm.min(axis=0), mm.max(axis=0), color=color, alpha=0.15, lw=0, label=f"{name}min-max")
    ax.fill_between(fraction, mean - std, mean + std, color=color, alpha=0.3, lw=0, label=f"{name}mean +- 1 std")
    ax.plot(fraction, mean, color=color, label=f"{name}mean")
    ax.set_xlabel("arc length / robot length")
    ax.set_ylabel("position error (mm)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def forces_vs_time(t, estimated, true=None, ax=None, title="", std=None):
    """Estimated force components (solid) against the truth (dashed). (N, 3) arrays in N;
    ``std`` (N, 3): a +-1 sigma band around the estimate (methods with error bars)."""
    fig, ax = _axes(ax)
    for c, name in enumerate("xyz"):
        ax.plot(t, estimated[:, c], color=f"C{c}", label=f"f{name} estimated")
        if std is not None:
            lo, hi = estimated[:, c] - std[:, c], estimated[:, c] + std[:, c]
            ax.fill_between(t, lo, hi, color=f"C{c}", alpha=0.2, lw=0, label=f"f{name} +- 1 sigma")
        if true is not None:
            ax.plot(t, true[:, c], color=f"C{c}", ls="--", label=f"f{name} true")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=7)
    return fig


def shapes_3d(shapes, forces=None, ax=None, title="", scale=1.0, estimated=None, estimated_forces=None):
    """Backbones in 3-D with force arrows, on equal axes (mm).

    shapes: list of (N_i, 3) positions (m); forces: list of (points (K, 3), forces (K, 3) in N)
    per shape, drawn as arrows of length scale * |f| (m per N). ``estimated`` /
    ``estimated_forces``: the estimates of the same samples, drawn dashed with blue arrows.
    """
    fig, ax = _axes(ax, projection="3d")
    drawn = []

    def arrows(spec, color, label):
        if spec is None:
            return
        pts, f = spec
        pts, f = 1e3 * np.asarray(pts), 1e3 * scale * np.asarray(f)
        ax.quiver(pts[:, 0], pts[:, 1], pts[:, 2], f[:, 0], f[:, 1], f[:, 2], color=color, arrow_length_ratio=0.2)
        drawn.extend([pts, pts + f])
        if label:
            ax.plot([], [], color=color, label=label)

    for i, p in enumerate(shapes):
        p = 1e3 * np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=f"C{i % 10}", label="truth (Cosserat)" if i == 0 else None)
        drawn.append(p)
        arrows(forces[i] if forces is not None else None, "r", "true force" if i == 0 else "")
    for i, p in enumerate(estimated or []):
        p = 1e3 * np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=f"C{i % 10}", ls="--", label="estimate" if i == 0 else None)
        drawn.append(p)
        arrows(estimated_forces[i] if estimated_forces is not None else None, "b", "estimated force" if i == 0 else "")
    pts = np.vstack(drawn)
    centre, half = (pts.max(axis=0) + pts.min(axis=0)) / 2, (pts.max(axis=0) - pts.min(axis=0)).max() / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return fig


def tip_error_vs_sample(errors_by_label, ax=None, title="", relative=False):
    """Tip position error per sample for several estimates: dict label -> (N,) in m, or with
    ``relative`` as fractions of the robot length (J_e), plotted in %."""
    fig, ax = _axes(ax)
    for i, (label, e) in enumerate(errors_by_label.items()):
        ax.plot((100 if relative else 1e3) * np.asarray(e), color=f"C{i}", label=label)
    ax.set_xlabel("sample")
    ax.set_ylabel("J_e (% of robot length)" if relative else "tip position error (mm)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def je_boxes(groups, ax=None, title=""):
    """J_e distributions: dict group label -> dict series label -> (N,) values (fractions)."""
    fig, ax = _axes(ax)
    labels = list(groups)
    series = list(next(iter(groups.values())))
    width = 0.8 / len(series)
    for j, name in enumerate(series):
        data = [100 * np.asarray(groups[g][name]) for g in labels]
        pos = np.arange(len(labels)) + (j - (len(series) - 1) / 2) * width
        bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=False)
        for b in bp["boxes"]:
            b.set_facecolor(f"C{j}")
            b.set_alpha(0.6)
        ax.plot([], [], color=f"C{j}", lw=6, alpha=0.6, label=name)
    ax.set_xticks(np.arange(len(labels)))
    ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("J_e (% of robot length)")
    ax.set_title(title)
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    fig.tight_layout()
    return fig


def force_band_3d(ax, point, force, covariance, scale=1.0, color="b", sigmas=1.0):
    """The ``sigmas`` ellipsoid of a force estimate, drawn at the head of its arrow on a 3-D Axes
    of ``shapes_3d`` (mm): point (3,) m, force (3,) N, covariance (3, 3) N^2, scale m per N."""
    values, vectors = np.linalg.eigh(0.5 * (np.asarray(covariance) + np.asarray(covariance).T))
    radii = 1e3 * scale * sigmas * np.sqrt(np.clip(values, 0.0, None))
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    centre = 1e3 * (np.asarray(point) + scale * np.asarray(force))
    surface = centre + (sphere * radii) @ vectors.T
    ax.plot_surface(surface[..., 0], surface[..., 1], surface[..., 2], color=color, alpha=0.25, linewidth=0)
    ax.plot([], [], color=color, alpha=0.4, lw=6, label=f"{sigmas:g}-sigma band")
    return ax.figure
