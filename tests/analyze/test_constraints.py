"""Constraint histories of metric runs (stages/analyze/constraints.py)."""

import numpy as np

from stages.analyze.constraints import run_report
from stages.io.timeseries import write_timeseries


def _run(tmp_path, times, dts, t_end):
    rows = [{"time": t, "step": i, "dt": dt, "H_L2": 1e-4, "M_L2": 1e-6, "G_L2": 1e-5,
             "min_lapse": 0.7} for i, (t, dt) in enumerate(zip(times, dts, strict=True))]
    write_timeseries(tmp_path / "diagnostics.nc", rows)
    (tmp_path / "scene.toml").write_text(
        f'[scene]\nname = "tov-dynamic"\nt_end = {t_end}\n'
        '[grid]\nlevels = 2\npoints_per_level = 16\nouter_boundary = 20.0\nsymmetry = "octant"\n')
    return run_report(tmp_path)[0]


def test_a_run_whose_rows_open_each_step_reached_its_end(tmp_path):
    """A particle run records each step's row at the step's start: the last row lies one dt
    before t_end and the run still reached it; one step short of that, it did not."""
    t = np.arange(10) * 0.25
    rep = _run(tmp_path, t, np.full(10, 0.25), t_end=2.5)
    assert rep["reached_end"] and rep["stable"]
    rep = _run(tmp_path, t[:-1], np.full(9, 0.25), t_end=2.5)
    assert not rep["reached_end"] and not rep["stable"]
    # a vacuum run closes its series with the final state (dt = 0)
    rep = _run(tmp_path, np.append(t, 2.5), np.append(np.full(10, 0.25), 0.0), t_end=2.5)
    assert rep["reached_end"]
