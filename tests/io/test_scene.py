from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stages.errors import UserInputError
from stages.io.scene import SCHEMA, Key, check_scene, describe_schema, dump_scene, load_scene
from stages.physics import units

SHOCKTUBE = Path(__file__).resolve().parents[2] / "pipelines" / "scenes" / "shocktube.toml"

MINIMAL = '[scene]\nname = "tube"\nspacetime = "minkowski"\nt_end = 0.4\n'
COWLING = ('[scene]\nname = "tov"\nspacetime = "cowling"\nt_end = "5 ms"\n'
           '[grid]\nlevels = 6\npoints_per_level = 48\nouter_boundary = "88.6 km"\n')


def load(tmp_path, text, overrides=()):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return load_scene(path, overrides)


def test_minimal_scene_fills_every_default(tmp_path):
    scene = load(tmp_path, MINIMAL)
    assert scene["scene"] == {"name": "tube", "spacetime": "minkowski", "t_end": 0.4}
    assert scene["eos"] == {"kind": "ideal_gas", "gamma": 5 / 3, "K": 0.0, "gamma_th": 1.75}
    assert scene["hydro"] == {
        "kernel": "wendland_c6", "neighbours": 0, "gradients": "matrix", "reconstruction": True,
        "conduction": "signal",
        "dissipation_max": 1.0, "dissipation_min": 0.1, "trigger_eps0": 1e-4,
        "trigger_eps1": 5e-2, "decay_time": 30.0, "courant": 0.2, "integrator": "ssprk3",
        "con2prim_tolerance": 1e-10, "con2prim_max_iterations": 100,
    }
    assert scene["domain"] == {"periodic": ["x", "y", "z"]}
    assert scene["output"] == {
        "snapshot_every": 0.1, "checkpoint_every": 0.1, "diagnostics_every": 0.0, "adm_radii": [],
        "diagnostics": ["energy", "momentum", "baryon_number", "con2prim", "dissipation"],
    }
    assert "grid" not in scene  # a Minkowski scene builds no mesh
    assert scene["_source"] == str(tmp_path / "scene.toml")


def test_units_convert_to_code_units(tmp_path):
    scene = load(tmp_path, COWLING + '[output]\nsnapshot_every = "0.5 ms"\n')
    assert scene["scene"]["t_end"] == pytest.approx(5 / units.TIME_MS)
    assert scene["output"]["snapshot_every"] == pytest.approx(0.5 / units.TIME_MS)
    assert scene["grid"]["outer_boundary"] == pytest.approx(88.6 / units.LENGTH_KM)
    assert scene["grid"]["outer_boundary"] == pytest.approx(60.0, rel=1e-4)
    assert (scene["grid"]["levels"], scene["grid"]["symmetry"]) == (6, "none")
    assert isinstance(load(tmp_path, MINIMAL.replace("0.4", "2"))["scene"]["t_end"], float)


def _missing(key):
    return MINIMAL.replace(f"{key} =", f"# {key} =")


@pytest.mark.parametrize("text,overrides,match", [
    (MINIMAL + "[hydro]\nkernal = 'wendland_c4'\n", (),
     r"unknown key 'hydro.kernal' in .*scene.toml; did you mean 'hydro.kernel'\?"),
    (MINIMAL + "[hydro]\nt_end = 1.0\n", (), r"unknown key 'hydro.t_end'.*'scene.t_end'"),
    ("courant = 0.3\n" + MINIMAL, (), r"unknown key 'courant'.*did you mean 'hydro.courant'"),
    (MINIMAL + "[hydr]\n", (), r"unknown table '\[hydr\]'.*did you mean '\[hydro\]'"),
    (MINIMAL + "[hydro]\nfoo = 1\n", (), r"unknown key 'hydro.foo'.*; \[hydro\] takes 'kernel', "),
    (MINIMAL + "[hydro]\nneighbours = 'many'\n", (),
     r"^hydro.neighbours must be an integer \(got 'many'\)$"),
    (MINIMAL + "[hydro]\nneighbours = true\n", (), r"hydro.neighbours must be an integer"),
    (MINIMAL + "[hydro]\nreconstruction = 1\n", (), r"hydro.reconstruction must be true or false"),
    (MINIMAL + "[output]\ndiagnostics = 'energy'\n", (), r"output.diagnostics must be a list"),
    (MINIMAL + "[hydro]\ncourant = 1.5\n", (), r"hydro.courant must be in \(0, 1\] \(got 1.5\)"),
    (MINIMAL + "[hydro]\nneighbours = 5\n", (), r"hydro.neighbours must be 0 .* or >= 8"),
    (MINIMAL + "[eos]\ngamma = 1\n", (), r"eos.gamma must be > 1 \(got 1\)"),
    (MINIMAL.replace("0.4", '"-5 ms"'), (), r"scene.t_end must be >= 0 \(got '-5 ms'\)"),
    (MINIMAL.replace("0.4", '"5 parsec"'), (), r"scene.t_end: unknown time unit 'parsec'"),
    (MINIMAL + "[hydro]\nkernel = 'gaussian'\n", (),
     r"hydro.kernel must be one of 'wendland_c6', 'wendland_c4', 'wendland_c2', 'cubic_spline'"),
    (MINIMAL.replace("minkowski", "schwarzschild"), (), r"scene.spacetime must be one of"),
    (MINIMAL + "[output]\ndiagnostics = ['energi']\n", (),
     r"each entry of output.diagnostics must be one of 'energy'.* \(got 'energi'\)"),
    (MINIMAL + "[domain]\nperiodic = ['x', 'w']\n", (), r"each entry of domain.periodic"),
    (_missing("t_end"), (), r"missing required key 'scene.t_end'; add it under \[scene\]"),
    (_missing("name"), (), r"missing required key 'scene.name'"),
    (MINIMAL + "[grid]\nlevels = 2\n", (),
     r"\[grid\] must be absent when scene.spacetime = 'minkowski'"),
    (MINIMAL, ("grid.levels=2",), r"\[grid\] must be absent"),
    (MINIMAL.replace("minkowski", "cowling"), (),
     r"\[grid\] is required when scene.spacetime = 'cowling'; add it with levels, "
     r"points_per_level, outer_boundary"),
    (COWLING.replace("levels = 6\n", ""), (), r"missing required key 'grid.levels'"),
    (MINIMAL + "[hydro]\ndissipation_min = 2.0\n", (),
     r"hydro.dissipation_min must be <= hydro.dissipation_max \(got 2.0 and 1.0\)"),
    (MINIMAL + "[hydro]\ntrigger_eps1 = 1e-5\n", (),
     r"hydro.trigger_eps0 must be < hydro.trigger_eps1"),
    (MINIMAL, ("hydro.neighbours",), r"override 'hydro.neighbours' has no '='"),
    (MINIMAL, ("hydro.kernal=wendland_c4",),
     r"unknown key 'hydro.kernal' in override 'hydro.kernal=wendland_c4'; did you mean "
     r"'hydro.kernel'"),
    (MINIMAL, ("neighbours=100",), r"unknown key 'neighbours'.*'hydro.neighbours'"),
    (MINIMAL, ("mesh.levels=2",), r"unknown key 'mesh.levels'.*'grid.levels'"),
    (MINIMAL, ("hydro.neighbours=many",), r"hydro.neighbours must be an integer \(got 'many'\)"),
    (MINIMAL + "[hydro]\nneighbours = \n", (), r"scene.toml is not valid TOML: .*line 6, column"),
    (MINIMAL + "[[hydro]]\n", (), r"'hydro' in .* must be a table \[hydro\]"),
])
def test_bad_input_is_one_sentence(tmp_path, text, overrides, match):
    with pytest.raises(UserInputError, match=match) as info:
        load(tmp_path, text, overrides)
    message = str(info.value)
    assert "\n" not in message and ". " not in message


def test_missing_file(tmp_path):
    with pytest.raises(UserInputError, match=r"scene file .*nowhere.toml does not exist$"):
        load_scene(tmp_path / "nowhere.toml")


def test_overrides_change_values_with_their_types(tmp_path):
    scene = load(tmp_path, MINIMAL, (
        "hydro.neighbours=100", "hydro.reconstruction=false", "hydro.kernel=wendland_c4",
        'output.diagnostics=["energy"]', "eos.gamma=2", 'scene.name=true', "domain.periodic=[]",
        " hydro.courant = 0.3 ",
    ))
    assert scene["hydro"]["neighbours"] == 100 and type(scene["hydro"]["neighbours"]) is int
    assert scene["hydro"]["reconstruction"] is False
    assert scene["hydro"]["kernel"] == "wendland_c4"
    assert scene["hydro"]["courant"] == 0.3
    assert scene["output"]["diagnostics"] == ["energy"]
    assert scene["eos"]["gamma"] == 2.0 and type(scene["eos"]["gamma"]) is float
    assert scene["scene"]["name"] == "true"  # a string key takes the word, not the boolean
    assert scene["domain"]["periodic"] == []


@pytest.mark.parametrize("override,t_end", [
    ('scene.t_end="5 ms"', 5 / units.TIME_MS),
    ("scene.t_end=5 ms", 5 / units.TIME_MS),
    ("scene.t_end=0.2", 0.2),
])
def test_time_overrides(tmp_path, override, t_end):
    assert load(tmp_path, MINIMAL, (override,))["scene"]["t_end"] == pytest.approx(t_end)


def test_override_fixes_the_file_before_validation(tmp_path):
    scene = load(tmp_path, MINIMAL + "[hydro]\nneighbours = 5\n", ("hydro.neighbours=64",))
    assert scene["hydro"]["neighbours"] == 64


def _typed(scene):
    return {t: {k: (type(v), v) for k, v in values.items()}
            for t, values in scene.items() if t != "_source"}


@pytest.mark.parametrize("text,overrides", [
    (MINIMAL, ()),
    (COWLING, ("hydro.neighbours=300", "grid.symmetry=bitant", "output.diagnostics=[]")),
    (SHOCKTUBE.read_text(), ()),
])
def test_dump_load_round_trip(tmp_path, text, overrides):
    scene = load(tmp_path, text, overrides)
    dumped = tmp_path / "dumped.toml"
    dumped.write_text(dump_scene(scene))
    assert _typed(load_scene(dumped)) == _typed(scene)


@settings(max_examples=40, deadline=None)
@given(name=st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=12),
       courant=st.floats(min_value=1e-300, max_value=1.0))
def test_round_trip_keeps_any_name_and_float(tmp_path_factory, name, courant):
    tmp_path = tmp_path_factory.mktemp("rt")
    scene = load(tmp_path, MINIMAL, (f"hydro.courant={courant!r}",))
    scene["scene"]["name"] = name
    dumped = tmp_path / "dumped.toml"
    dumped.write_text(dump_scene(scene), encoding="utf-8")
    back = load_scene(dumped)
    assert back["scene"]["name"] == name and back["hydro"]["courant"] == courant


def test_shocktube_scene_loads():
    scene = load_scene(SHOCKTUBE)
    assert scene["scene"] == {"name": "shocktube", "spacetime": "minkowski", "t_end": 0.4}
    assert scene["eos"]["kind"] == "ideal_gas" and scene["eos"]["gamma"] == 5 / 3
    h = scene["hydro"]
    assert (h["kernel"], h["neighbours"], h["gradients"], h["reconstruction"], h["courant"]) == (
        "wendland_c6", 200, "matrix", True, 0.2)
    assert scene["domain"]["periodic"] == ["x", "y", "z"]
    assert (scene["output"]["snapshot_every"], scene["output"]["checkpoint_every"]) == (0.1, 0.1)
    assert "grid" not in scene


def test_check_scene_says_what_is_composed(tmp_path):
    summary = check_scene(SHOCKTUBE)
    assert "minkowski: no mesh, no coupling" in summary
    assert "wendland_c6 with 200 neighbours" in summary
    path = tmp_path / "tov.toml"
    path.write_text(COWLING)
    summary = check_scene(path, ("grid.symmetry=octant",))
    assert "frozen metric" in summary and "6 levels of 48^3 points" in summary
    assert "symmetry octant" in summary
    with pytest.raises(UserInputError, match="hydro.courant"):
        check_scene(SHOCKTUBE, ("hydro.courant=2",))


def test_describe_schema_lists_every_key():
    text = describe_schema()
    for table, spec in SCHEMA.items():
        assert f"[{table}]" in text
        for key in spec.keys:
            assert f"  {key} (" in text
    assert "t_end (time, required, >= 0)" in text
    assert 'kernel (str, default "wendland_c6", one of wendland_c6|' in text


def test_a_new_schema_entry_needs_nothing_else(tmp_path, monkeypatch):
    monkeypatch.setitem(SCHEMA["hydro"].keys, "smoothing_iterations", Key("int", 3, "iterations"))
    assert load(tmp_path, MINIMAL)["hydro"]["smoothing_iterations"] == 3
    scene = load(tmp_path, MINIMAL, ("hydro.smoothing_iterations=5",))
    assert scene["hydro"]["smoothing_iterations"] == 5
