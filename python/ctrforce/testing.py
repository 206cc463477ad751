"""The test kit, from Python: the paper's robot and path, a Cosserat ground truth along any
path with any loads, and analytic references. The same C++ code the library's own tests use
(``ctrforce/simulation/testing.hpp``), so each is defined once."""

from ._core.testing import (  # noqa: F401
    TruthSample,
    circular_arc,
    elastica_tip,
    mean_shape_error,
    paper_path,
    paper_table2_robot,
    truth_along,
)

__all__ = [
    "TruthSample",
    "circular_arc",
    "elastica_tip",
    "mean_shape_error",
    "paper_path",
    "paper_table2_robot",
    "truth_along",
]
