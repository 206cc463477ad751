"""ctrforce: contact-force and shape estimation for concentric tube robots.

The numerics live in the C++ core (``ctrforce._core``); this package re-exports it.
Units are SI; frames and actuation follow docs/how-to/units-frames.md (alpha at the proximal end, beta = exterior
length, tubes innermost first).
"""

from . import metrics  # noqa: E402, F401
from ._core import (  # noqa: F401
    Actuation,
    ConvergenceError,
    CosseratIntegrator,
    CosseratOptions,
    CosseratResult,
    CosseratSolver,
    CosseratStability,
    Estimate,
    Estimator,
    EstimatorMethod,
    InputError,
    Loads,
    ObserverGain,
    ObserverMode,
    ObserverOptions,
    PcsJacobians,
    PcsModel,
    PcsOptions,
    PcsState,
    PlausibilityCheck,
    Robot,
    SampleStatus,
    Scenario,
    ShapeModelKind,
    ShapeOptions,
    ShapeResult,
    SimulatedSample,
    Switching,
    TrackerFrame,
    TrackerLog,
    Tube,
    __version__,
    equilibria,
    format_robot_toml,
    format_tracker_toml,
    load_robot,
    load_scenario,
    load_tracker,
    observer_gain,
    parse_robot_toml,
    parse_scenario_toml,
    parse_tracker_toml,
    pcc_shape,
    pcs_shape,
    shape,
    simulate,
    solve_lyapunov,
    tracked_points,
    transition_points,
)
from .calibration import CalibrationError, CalibrationResult, calibrate  # noqa: E402, F401


def data_dir():
    """Folder with the shipped ``robots/`` and ``scenarios/`` (inside the package when installed,
    the repository when run from a source tree)."""
    import pathlib

    here = pathlib.Path(__file__).resolve().parent
    for candidate in (here / "data", here.parents[1]):
        if (candidate / "robots").is_dir() and (candidate / "scenarios").is_dir():
            return candidate
    raise FileNotFoundError("ctrforce: shipped robots/ and scenarios/ not found")


__all__ = [
    "data_dir",
    "ShapeModelKind",
    "ShapeOptions",
    "ShapeResult",
    "shape",
    "equilibria",
    "CosseratStability",
    "Actuation",
    "ConvergenceError",
    "CosseratIntegrator",
    "CosseratOptions",
    "CosseratResult",
    "CosseratSolver",
    "InputError",
    "Loads",
    "Robot",
    "Tube",
    "__version__",
    "load_robot",
    "parse_robot_toml",
    "transition_points",
    "Scenario",
    "SimulatedSample",
    "load_scenario",
    "parse_scenario_toml",
    "simulate",
    "Estimate",
    "Estimator",
    "EstimatorMethod",
    "ObserverMode",
    "ObserverOptions",
    "SampleStatus",
    "Switching",
    "ObserverGain",
    "PcsJacobians",
    "PcsModel",
    "PcsOptions",
    "PcsState",
    "PlausibilityCheck",
    "observer_gain",
    "pcc_shape",
    "pcs_shape",
    "solve_lyapunov",
    "TrackerFrame",
    "TrackerLog",
    "load_tracker",
    "metrics",
    "tracked_points",
    "parse_tracker_toml",
    "format_tracker_toml",
    "format_robot_toml",
    "calibrate",
    "CalibrationError",
    "CalibrationResult",
]
