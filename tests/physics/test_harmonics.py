"""Spin-weighted harmonics against the closed forms of GW.md C.2, orthonormality and decomposition."""

import numpy as np
import pytest

from stages.physics.harmonics import decompose, modes_list, sphere_grid, sylm

TH, PH = 1.1, 0.7


@pytest.mark.parametrize("m,expected", [
    (2, np.sqrt(5 / (64 * np.pi)) * (1 + np.cos(TH)) ** 2 * np.exp(2j * PH)),
    (1, np.sqrt(5 / (16 * np.pi)) * np.sin(TH) * (1 + np.cos(TH)) * np.exp(1j * PH)),
    (0, np.sqrt(15 / (32 * np.pi)) * np.sin(TH) ** 2),
    (-1, np.sqrt(5 / (16 * np.pi)) * np.sin(TH) * (1 - np.cos(TH)) * np.exp(-1j * PH)),
    (-2, np.sqrt(5 / (64 * np.pi)) * (1 - np.cos(TH)) ** 2 * np.exp(-2j * PH)),
])
def test_l2_closed_forms(m, expected):
    assert abs(sylm(-2, 2, m, TH, PH) - expected) < 1e-14


def test_spin_zero_is_the_ordinary_harmonic():
    # Y_10 = sqrt(3/4pi) cos(theta), Y_11 = -sqrt(3/8pi) sin(theta) e^{i phi} (Condon-Shortley)
    assert abs(sylm(0, 1, 0, TH, PH) - np.sqrt(3 / (4 * np.pi)) * np.cos(TH)) < 1e-14
    assert abs(sylm(0, 1, 1, TH, PH) + np.sqrt(3 / (8 * np.pi)) * np.sin(TH) * np.exp(1j * PH)) < 1e-14


def test_orthonormal_on_the_quadrature_grid():
    theta, phi, w = sphere_grid(12, 24)
    assert abs(w.sum() - 4 * np.pi) < 1e-12
    modes = modes_list(6)
    basis = np.array([sylm(-2, l, m, theta, phi) for l, m in modes])
    gram = (basis * w) @ basis.conj().T
    assert np.abs(gram - np.eye(len(modes))).max() < 1e-12


def test_decompose_recovers_coefficients_and_the_poles_are_regular():
    rng = np.random.default_rng(3)
    modes = modes_list(4)
    coef = rng.normal(size=len(modes)) + 1j * rng.normal(size=len(modes))
    theta, phi, _ = sphere_grid(10, 20)
    field = sum(c * sylm(-2, l, m, theta, phi) for c, (l, m) in zip(coef, modes, strict=True))
    assert np.abs(decompose(field, -2, 4, 10, 20) - coef).max() < 1e-12
    # the l = 2, m = 2 harmonic is finite (and maximal) on the north pole, zero on the south
    assert abs(sylm(-2, 2, 2, 0.0, 0.0)) == pytest.approx(np.sqrt(5 / (4 * np.pi)))
    assert abs(sylm(-2, 2, 2, np.pi, 0.0)) < 1e-16
