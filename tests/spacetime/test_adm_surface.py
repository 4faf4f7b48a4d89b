"""ADM mass and angular momentum on coordinate spheres (stages.spacetime.adm_surface).

What the physics fixes: on the TOV star's metric (isotropic Schwarzschild outside) the ADM
integrand gives M (1 + M/2r)^3 at radius r, the conformal factor's flux M itself, and J = 0;
on a Kerr hole in Kerr-Schild coordinates (not conformally flat) M_adm is M and J_z is
a M = chi M^2 on every sphere."""

import numpy as np
import pytest

from stages.errors import UserInputError
from stages.initial_data import tov
from stages.physics.eos import make_eos
from stages.spacetime.adm_surface import ADMSurfaces
from stages.spacetime.mesh import MeshLayout
from stages.spacetime.tov_metric import tov_bssn
from stages.spacetime.vacuum_data import initial_bssn


@pytest.mark.parametrize("symmetry", ["octant", "bitant", "none"])
def test_tov_star_mass_at_every_radius(symmetry):
    star = tov.solve_tov(make_eos("polytrope", K=100.0, gamma=2.0), 1.28e-3)
    layout = MeshLayout(levels=3, points=32, outer=80.0, symmetry=symmetry)
    adm = ADMSurfaces([15.0, 30.0, 55.0], layout)
    row = adm.row(tov_bssn(star, layout), layout)
    for r in (15, 30, 55):
        assert row[f"M_adm_r{r}"] == pytest.approx(star.M * (1 + star.M / (2 * r)) ** 3, rel=1e-6)
        assert row[f"M_psi_r{r}"] == pytest.approx(star.M, rel=1e-6)
        assert row[f"J_adm_r{r}"] == 0.0


def test_kerr_mass_and_spin_on_every_sphere():
    """Measured at r = 10, 20, 40: M_adm - 1 = -1.7e-9 ... -1.4e-9 and J - chi = 1.7e-9 ...
    2.0e-9: the ADM integrand and the covariant J flux are exact on Kerr-Schild spheres
    (vacuum, phi a Killing vector), so the interpolation is all that errs; the flat-measure J
    would be 0.106 ... 0.026 high."""
    chi = 0.5
    layout = MeshLayout(levels=4, points=48, outer=80.0, symmetry="bitant")
    u = initial_bssn("kerr-schild", {"amplitude": 0.0, "mass": 1.0, "spin": chi}, layout, 4)
    adm = ADMSurfaces([10.0, 20.0, 40.0], layout)
    m, _, j = np.array([adm.integrals(u, layout, r) for r in (10.0, 20.0, 40.0)]).T
    assert np.allclose(m, 1.0, atol=1e-8) and np.allclose(j, chi, atol=1e-8)


def test_radii_beyond_the_mesh_are_refused():
    layout = MeshLayout(levels=2, points=32, outer=40.0, symmetry="octant")
    with pytest.raises(UserInputError, match="adm_radii must lie inside level 0"):
        ADMSurfaces([39.0], layout)
