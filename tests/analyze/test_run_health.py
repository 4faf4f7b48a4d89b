"""Run-health figures from a diagnostics time series (stages/analyze/run_health.py)."""

import numpy as np
import xarray as xr

from stages.analyze.run_health import run_health


def test_the_central_density_trend_separates_a_drift_from_the_oscillation():
    """rho_c = 1 + 0.1 sin(2 pi f t) + d t / T over 14.4 periods (the tov-dynamic star over
    10 ms): the fitted line's change recovers d to 1.5 % of the oscillation's amplitude, the
    mean is d / 2, and the largest change is the oscillation's (which the trend is not)."""
    t = np.linspace(0.0, 2030.0, 4001)
    f = 14.4 / t[-1]
    for d in (0.0, -0.03):
        rc = 1.28e-3 * (1.0 + 0.1 * np.sin(2 * np.pi * f * t) + d * t / t[-1])
        ds = xr.Dataset({"central_density": ("time", rc)}, coords={"time": t})
        rep = run_health(ds)
        assert abs(rep["central_density_trend"] - d) < 1.5e-3, rep
        assert abs(rep["mean_central_density_change"] - d / 2) < 3e-3, rep
        assert rep["max_central_density_change"] > 0.099
