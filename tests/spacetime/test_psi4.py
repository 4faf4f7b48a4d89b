"""psi4 extraction: the analytic Teukolsky wave (convergence, sign convention, other modes),
mirror symmetry, Schwarzschild (psi4 = 0, type D), and refusals."""

import numpy as np
import pytest

from stages.errors import UserInputError
from stages.physics.harmonics import decompose, modes_list, sphere_grid
from stages.spacetime import bssn_rhs, teukolsky
from stages.spacetime.mesh import MeshLayout
from stages.spacetime.psi4 import Extraction
from stages.spacetime.vacuum_data import bssn_at, initial_bssn

A, WIDTH = 1e-5, 1.0
I20 = modes_list(4).index((2, 0))


def teukolsky_state(layout, t, amplitude=A):
    return bssn_at("teukolsky", {"amplitude": amplitude, "width": WIDTH}, layout, 4, t)


def reference_modes(t, r, n_theta=16, n_phi=32):
    th, ph, _ = sphere_grid(n_theta, n_phi)
    x, y, z = r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)
    return decompose(teukolsky.psi4_reference(t, x, y, z, A, WIDTH), -2, 4, n_theta, n_phi)


def test_reference_far_field_is_hddot_plus_minus_i_hddot_cross():
    # r psi4^{20} -> sqrt(6 pi/5) F''''''(t - r) (GW.md C.5) with O(1/r) corrections: this
    # fixes the sign convention psi4 = hdd_+ - i hdd_x for h_+ = h_thth of the TT strain
    u = -0.5
    exact = np.sqrt(6 * np.pi / 5) * teukolsky._f1(6, u, A, WIDTH)
    err = [abs(r * reference_modes(r + u, r)[I20] - exact) / abs(exact) for r in (40.0, 80.0)]
    assert err[1] < 3e-3 and err[0] / err[1] == pytest.approx(2.0, rel=0.05)


def test_teukolsky_data_satisfy_the_constraints_at_fourth_order():
    # the data solve the linearised equations: H is truncation error plus O(a^2), which a tiny
    # amplitude pushes below it (a = 1e-5 leaves a floor of 1e-3 of d^2 h near the origin)
    norms = []
    for n in (48, 96):
        lay = MeshLayout(levels=1, points=n, outer=8.0, symmetry="octant")
        g = lay.ghost + 2
        u = teukolsky_state(lay, 0.0, amplitude=1e-10)
        ham = bssn_rhs.constraints(u[0], lay.dx(0), 4, ghost=lay.ghost)[0]
        norms.append(np.sqrt(np.mean(ham[g:-g, g:-g, g:-g] ** 2)))
    assert np.log2(norms[0] / norms[1]) > 3.5


def test_psi4_of_the_analytic_wave_converges_at_fourth_order():
    t, r = 6.3, 6.0
    ref = reference_modes(t, r)
    errors, others = [], []
    for n in (48, 96):
        lay = MeshLayout(levels=1, points=n, outer=8.0, symmetry="octant")
        modes = Extraction(lay, [r])(teukolsky_state(lay, t))[0]
        errors.append(abs(modes[I20] - ref[I20]) / abs(ref[I20]))
        others.append(np.abs(np.delete(modes, I20)).max() / abs(ref[I20]))
    assert errors[1] < 5e-3 and np.log2(errors[0] / errors[1]) > 3.6
    assert others[1] < 1e-3 and others[0] / others[1] > 8  # no l != 2 or m != 0 content


def test_octant_mesh_gives_the_full_grid_modes():
    t, radii = 5.5, [2.5, 5.0]
    full = MeshLayout(levels=1, points=48, outer=8.0, symmetry="none")
    octant = MeshLayout(levels=1, points=48, outer=8.0, symmetry="octant")
    a = Extraction(full, radii)(teukolsky_state(full, t))
    b = Extraction(octant, radii)(teukolsky_state(octant, t))
    assert np.abs(a - b).max() < 1e-12 * np.abs(a).max()


def test_schwarzschild_has_no_psi4():
    # the BCL tetrad's l and n are Schwarzschild's principal null directions: psi4 = 0 exactly,
    # so what is left is truncation error, falling at fourth order, far below M / r^3
    r, sizes = 5.0, []
    for n in (32, 64):
        lay = MeshLayout(levels=1, points=n, outer=8.0, symmetry="octant")
        u = initial_bssn("puncture", {"mass": 1.0, "lapse": "one", "amplitude": 0.0}, lay, 4)
        sizes.append(np.abs(Extraction(lay, [r])(u)).max())
    assert sizes[1] < 1e-4 / r**3 and np.log2(sizes[0] / sizes[1]) > 3.5


def test_spheres_must_fit_the_mesh():
    lay = MeshLayout(levels=2, points=32, outer=8.0, symmetry="octant")
    with pytest.raises(UserInputError, match="radii must be <="):
        Extraction(lay, [7.9])
    assert [s.level for s in Extraction(lay, [1.0, 5.0]).spheres] == [1, 0]
    with pytest.raises(UserInputError, match="n_theta"):
        Extraction(lay, [1.0], l_max=8, n_theta=8)


def test_evolved_wave_matches_the_analytic_psi4():
    # BSSN evolution of the wave (w = 2, dx = w / 4, octant, radiative boundary at 8): psi4^{20}
    # at r = 5 over the whole pulse (t = 1..9) against the linearised solution
    from stages.evolve.vacuum_driver import VacuumRun
    from stages.io.scene import load_scene

    scene = load_scene("pipelines/scenes/gw-teukolsky.toml", [
        "grid.points_per_level=32", "grid.outer_boundary=8.0", "gw.radii=[5.0]",
        "vacuum.width=2.0", "scene.t_end=9.0", "output.diagnostics_every=0.25"])
    run = VacuumRun(scene, VacuumRun.from_scene(scene, "unused").u, "unused")
    while run.t < 9.0 - 1e-9:
        run.step(9.0)  # records psi4 with each diagnostics row
    times, values = np.array(run.psi4.times), np.array(run.psi4.values)[:, 0, I20]
    th, ph, _ = sphere_grid(16, 32)
    x, y, z = 5.0 * np.sin(th) * np.cos(ph), 5.0 * np.sin(th) * np.sin(ph), 5.0 * np.cos(th)
    ref = np.array([decompose(teukolsky.psi4_reference(t, x, y, z, 1e-6, 2.0), -2, 4, 16, 32)[I20]
                    for t in times])
    late = times >= 1.0
    err = np.abs(values - ref)[late].max() / np.abs(ref).max()
    assert err < 0.06  # measured 0.044
