"""The scores of estimates against the truth, one definition of each (the C++
``ctrforce/simulation/metrics.hpp``, bound): the demo, the report, the tracking benchmark and the
studies use these. Arrays are (N, 3), one row per sample; ``mask`` (N,) bool selects the
samples scored (None: all)."""

from ._core.metrics import (  # noqa: F401
    coverage,
    force_error_of_rms_force,
    lateral_force_error,
    left_after_release,
    mean_force_error,
    mean_relative_force_error,
    settle_samples,
    tip_error,
)

__all__ = [
    "coverage",
    "force_error_of_rms_force",
    "lateral_force_error",
    "left_after_release",
    "mean_force_error",
    "mean_relative_force_error",
    "settle_samples",
    "tip_error",
]
