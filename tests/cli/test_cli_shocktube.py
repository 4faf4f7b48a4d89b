"""The shock-tube pipeline from the command line: set-up, evolution, analysis, bad input."""

import json

import h5py
import pytest
from click.testing import CliRunner

from sphincs_cli import analyze, evolve
from sphincs_cli import id as id_cli

SCENE = "pipelines/scenes/shocktube.toml"


def invoke(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tube")
    path = tmp / "tube.h5"
    r = invoke(id_cli, ["shocktube", "--left", "rho=10,p=13.333333333333334,v=0",
                        "--right", "rho=1,p=1e-6,v=0", "--gamma", "5/3", "--nx", "24", "-o", str(path)])
    assert r.exit_code == 0, r.output
    return path


def test_pipeline_end_to_end(tube, tmp_path):
    out = tmp_path / "run"
    r = invoke(evolve, [SCENE, "--initial", str(tube), "--out", str(out), "hydro.neighbours=60",
                        "scene.t_end=0.05", "output.snapshot_every=0.05"])
    assert r.exit_code == 0, r.output
    assert "progress" in r.stderr or "t:" in r.stderr
    assert {p.name for p in out.iterdir()} >= {"scene.toml", "diagnostics.nc", "checkpoint.h5",
                                               "snap_000000.h5"}
    assert "neighbours = 60" in (out / "scene.toml").read_text()
    plot = tmp_path / "tube.png"
    r = invoke(analyze, ["shocktube", str(out), "--json", "--plot", str(plot)])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["exact"]["p_star"] == pytest.approx(1.4479, abs=1e-4)
    assert rep["L1_rho"] > 0 and rep["conservation"]["energy_drift"] < 1e-12
    assert plot.is_file()
    # an existing run is not overwritten by accident, but can be continued
    r = invoke(evolve, [SCENE, "--initial", str(tube), "--out", str(out), "hydro.neighbours=60"])
    assert r.exit_code == 2 and "already holds a run" in r.stderr
    r = invoke(evolve, [SCENE, "--restart", "--out", str(out), "hydro.neighbours=60",
                        "scene.t_end=0.08", "output.snapshot_every=0.05"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "checkpoint.h5") as h5:
        assert h5.attrs["time"] == pytest.approx(0.08)


def test_check_config(tmp_path):
    r = invoke(evolve, [SCENE, "--check-config", "hydro.neighbours=100"])
    assert r.exit_code == 0 and "minkowski: no mesh" in r.stdout
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args,match", [
    (["--left", "rho=10,p=13.33", "--right", "rho=1"], "lacks p"),
    (["--left", "rho=-1,p=1,v=0", "--right", "rho=1,p=1,v=0"], "positive"),
    (["--left", "rho=1,p=1,v=1.2", "--right", "rho=1,p=1,v=0"], "|v| < 1"),
    (["--left", "density=1", "--right", "rho=1,p=1,v=0"], "rho=...,p=...,v=..."),
    (["--left", "vacuum", "--right", "vacuum"], "vacuum"),
])
def test_bad_states(tmp_path, args, match):
    r = invoke(id_cli, ["shocktube", *args, "-o", str(tmp_path / "t.h5")])
    assert r.exit_code == 2 and match in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_bad_evolve_input(tube, tmp_path):
    star = tmp_path / "star.h5"
    assert invoke(id_cli, ["tov", "--rho-c", "1e-3", "-o", str(star)]).exit_code == 0
    cases = [
        ([SCENE, "--initial", str(star)], "not a sphincs-particles file"),
        ([SCENE, "--initial", str(tube), "hydro.kernal=wendland_c4"], "did you mean"),
        ([SCENE, "--initial", str(tube), "scene.t_end=-1"], "t_end"),
        ([SCENE, "--initial", str(tube), "scene.t_end=0"], "t_end"),
        ([SCENE, "--initial", str(tube), "eos.gamma=1.4"], "EOS"),
        ([SCENE], "--initial"),
        ([str(tmp_path / "missing.toml"), "--initial", str(tube)], "missing.toml"),
    ]
    for args, match in cases:
        out = tmp_path / "out"
        r = invoke(evolve, [*args, "--out", str(out)])
        assert r.exit_code == 2, (args, r.output)
        assert match in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
        assert not out.exists(), args


def test_sigterm_stops_with_a_checkpoint_and_exit_143(tube, tmp_path, monkeypatch):
    import os
    import signal

    from sphincs_cli.common import Progress

    calls = []

    def kill_at_third(self, f, text=""):
        calls.append(f)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Progress, "fraction", kill_at_third)
    out = tmp_path / "run"
    r = invoke(evolve, [SCENE, "--initial", str(tube), "--out", str(out), "hydro.neighbours=60",
                        "scene.t_end=0.05"])
    assert r.exit_code == 143, r.output
    assert "stopped by SIGTERM at t = " in r.stderr and "--restart" in r.stderr
    assert "Traceback" not in r.output
    with h5py.File(out / "checkpoint.h5") as h5:
        assert h5.attrs["step"] == 3
