"""Fixtures shared across test packages: the 9x7x4 LORENE binary, computed once per session."""

import pytest

from stages.initial_data import lorene
from stages.physics import units

K_REF = units.lorene_kappa_to_K(0.03325, 2.0)
NO_LORENE = lorene.lorene_installed()
needs_lorene = pytest.mark.skipif(NO_LORENE is not None,
                                  reason=f"LORENE not installed ({NO_LORENE})")


@pytest.fixture(scope="session")
def binary9(tmp_path_factory):
    """A 9x7x4 irrotational Gamma = 2 binary (about 20-60 s), once per session."""
    if NO_LORENE is not None:
        pytest.skip(f"LORENE not installed ({NO_LORENE})")
    wd = tmp_path_factory.mktemp("lorene9")
    req = lorene.BinaryRequest(K=K_REF, gamma=2.0, baryon_mass=(1.625, 1.625),
                               separation_km=45.0, resolution=9)
    resu, figs = lorene.run_bin_star(req, wd)
    return resu, figs
