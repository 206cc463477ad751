"""ctrforce: contact-force and shape estimation for concentric tube robots.

The numerics live in the C++ core (``ctrforce._core``); this package re-exports it.
Units are SI; frames and actuation follow DESIGN.md (alpha at the proximal end, beta = exterior
length, tubes innermost first).
"""

from ._core import (  # noqa: F401
    Actuation,
    ConvergenceError,
    CosseratOptions,
    CosseratResult,
    CosseratSolver,
    InputError,
    Loads,
    Robot,
    Tube,
    __version__,
    load_robot,
    parse_robot_toml,
    transition_points,
    ObserverGain,
    PcsJacobians,
    PcsModel,
    PcsOptions,
    PcsState,
    observer_gain,
    pcc_shape,
    pcs_shape,
    solve_lyapunov,
)

__all__ = [
    "Actuation",
    "ConvergenceError",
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
    "ObserverGain",
    "PcsJacobians",
    "PcsModel",
    "PcsOptions",
    "PcsState",
    "observer_gain",
    "pcc_shape",
    "pcs_shape",
    "solve_lyapunov",
]
