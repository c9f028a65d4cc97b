"""Users of the run engine that batch or differentiate runs.

    batching      `sweep`: one vmapped batch of runs over coefficients
    window        the measured window: equilibrate, then a window-averaged angle and its noise
    slopes        `sensitivity`: dθ/dσ from the window, finite stencil or autodiff
                  (`slopes.DEFAULT_METHOD`); `finite_difference`
    calibration   `calibrate`: fit one σ to a target angle (`calibration.DEFAULT_SLOPE`)
    stability     `linear_modes`: growth rates of small perturbations of a configuration
"""
from .batching import batch_params, member_dt_limits, sweep
from .calibration import Calibration, calibrate
from .slopes import finite_difference, sensitivity
from .stability import LinearModes, linear_modes, linearised_dynamics

__all__ = ["sweep", "batch_params", "member_dt_limits", "sensitivity", "finite_difference", "calibrate",
           "Calibration", "linear_modes", "linearised_dynamics", "LinearModes"]
