import numpy as np
import pytest

from stages.evolve import sr_hydro
from stages.evolve.con2prim import prim_to_cons
from stages.evolve.sr_system import HydroParams, SRHydro, State
from stages.particles.density import density_sum
from stages.particles.neighbours import neighbour_lists, smoothing_lengths_and_neighbours
from stages.physics.eos import make_eos
from stages.physics.kernels import dw_dr_array

EOS = make_eos("ideal_gas", gamma=5 / 3)


def box_state(rng, m_side=8, jitter=0.15, hot=True):
    g = (np.arange(m_side) + 0.5) / m_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += jitter / m_side * rng.normal(size=x.shape)
    m = len(x)
    n = rng.uniform(0.5, 2.0, m) if hot else np.ones(m)
    u = rng.uniform(0.1, 1.0, m) if hot else np.full(m, 0.5)
    v = rng.normal(scale=0.3, size=(m, 3)) if hot else np.zeros((m, 3))
    v /= np.maximum(1.0, np.linalg.norm(v, axis=1) / 0.9)[:, None]
    N, S, e = prim_to_cons(n, u, v, EOS.table)
    state = State(x=x, S=S, e=e, K=rng.uniform(0.1, 1.0, m), nu=N / m, ids=np.arange(m),
                  p=EOS.pressure(n, u), h=np.full(m, 0.25))
    return state


@pytest.mark.parametrize("gradients", ["matrix", "kernel"])
@pytest.mark.parametrize("reconstruction", [True, False])
def test_momentum_and_energy_conserved_to_round_off(gradients, reconstruction):
    rng = np.random.default_rng(3)
    state = box_state(rng)
    params = HydroParams(neighbours=60, gradients=gradients, reconstruction=reconstruction)
    system = SRHydro(EOS, params, np.zeros(3), np.ones(3))
    ev = system.evaluate(state, state.K)
    assert ev.failed == 0
    scale = np.sum(state.nu * np.abs(ev.de)) + np.sum(state.nu[:, None] * np.abs(ev.dS))
    assert np.max(np.abs(np.sum(state.nu[:, None] * ev.dS, axis=0))) < 1e-13 * scale
    assert abs(np.sum(state.nu * ev.de)) < 1e-13 * scale


def test_right_hand_side_does_not_depend_on_the_thread_count():
    """The force pass adds each pair to both particles in fixed chunks: bitwise the same on
    one thread as on all of them."""
    numba = pytest.importorskip("numba")
    state = box_state(np.random.default_rng(8))
    system = SRHydro(EOS, HydroParams(neighbours=60), np.zeros(3), np.ones(3))
    full = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = system.evaluate(state, state.K)
    finally:
        numba.set_num_threads(full)
    many = system.evaluate(state, state.K)
    for name in ("dS", "de", "vsig"):
        np.testing.assert_array_equal(getattr(one, name), getattr(many, name))


def test_uniform_state_is_in_equilibrium():
    rng = np.random.default_rng(4)
    state = box_state(rng, jitter=0.0, hot=False)
    system = SRHydro(EOS, HydroParams(neighbours=60), np.zeros(3), np.ones(3))
    ev = system.evaluate(state, state.K)
    assert np.max(np.abs(ev.dS)) < 1e-12 and np.max(np.abs(ev.de)) < 1e-12


def test_matrix_gradients_are_exact_for_linear_fields():
    rng = np.random.default_rng(5)
    pos = rng.uniform(-1, 1, size=(1500, 3))
    h, off, idx = smoothing_lengths_and_neighbours(pos, 60)
    N = density_sum(pos, np.ones(1500), h, off, idx, 0)
    A = rng.normal(size=(3, 3))
    v = pos @ A.T
    u = pos @ np.array([0.3, -0.2, 0.5])
    cmat, ok, grad_v, grad_u = sr_hydro.gradients(1500, pos, 1 / N, h, off, idx, 0, sr_hydro.MATRIX, v, u)
    assert ok.all()
    np.testing.assert_allclose(grad_v, np.broadcast_to(A, grad_v.shape), atol=1e-10)
    np.testing.assert_allclose(grad_u, np.broadcast_to([0.3, -0.2, 0.5], grad_u.shape), atol=1e-10)


def test_pressure_forces_match_readable_twin():
    """Kernel-gradient forces without dissipation, against the pair sums written out in numpy."""
    rng = np.random.default_rng(6)
    pos = rng.uniform(0, 1, size=(400, 3))
    m = len(pos)
    h, _, _ = smoothing_lengths_and_neighbours(pos, 40)
    off, idx = neighbour_lists(pos, h, mode="symmetric")
    nu = rng.uniform(0.5, 1.5, m) / m
    N = density_sum(pos, nu, h, off, idx, 0)
    P = rng.uniform(0.1, 1.0, m)
    v = rng.normal(scale=0.2, size=(m, 3))
    zeros = np.zeros(m)
    cmat = np.zeros((m, 3, 3))
    dS, de, _ = sr_hydro.forces(m, pos, nu, h, N, P, v, np.full(m, 0.5), N, np.full(m, 0.3), zeros,
                                cmat, np.zeros(m, dtype=bool), np.zeros((m, 3, 3)), np.zeros((m, 3)),
                                off, idx, 0, EOS.table, False, True)
    dS_ref = np.zeros((m, 3))
    de_ref = np.zeros(m)
    for a in range(m):
        d = pos[a] - pos  # r_a - r_b
        r = np.linalg.norm(d, axis=1)
        r[a] = 1.0
        ga = (dw_dr_array(r, h[a]) / r)[:, None] * d  # grad_a W_ab(h_a)
        gb = (dw_dr_array(r, h) / r)[:, None] * d  # grad_a W_ab(h_b)
        ga[a] = gb[a] = 0
        pa, pb = P[a] / N[a] ** 2, P / N**2
        dS_ref[a] = -np.sum(nu[:, None] * (pa * ga + pb[:, None] * gb), axis=0)
        de_ref[a] = -np.sum(nu * (pa * np.sum(v * ga, axis=1) + pb * (gb @ v[a])))
    np.testing.assert_allclose(dS, dS_ref, rtol=1e-10, atol=1e-12 * np.abs(dS_ref).max())
    np.testing.assert_allclose(de, de_ref, rtol=1e-10, atol=1e-12 * np.abs(de_ref).max())


def _max_speed_twin(vpar, v2, cs):
    """Rosswog 2010 eq. 30: the larger |lambda_pm| of the relativistic Euler equations."""
    c2 = cs * cs
    root = cs * np.sqrt(np.maximum((1 - v2) * (1 - v2 * c2 - vpar**2 * (1 - c2)), 0.0))
    lp = (vpar * (1 - c2) + root) / (1 - v2 * c2)
    lm = (vpar * (1 - c2) - root) / (1 - v2 * c2)
    return np.maximum(np.abs(lp), np.abs(lm))


@pytest.mark.parametrize("conduct_at_rest", [True, False])
def test_dissipative_forces_match_readable_twin(conduct_at_rest):
    """Pressure and dissipation terms (kernel gradients, no reconstruction) of the pair-once
    force pass against the per-particle sums of the module doc written out in numpy."""
    rng = np.random.default_rng(9)
    m = 300
    pos = rng.uniform(0, 1, size=(m, 3))
    h, _, _ = smoothing_lengths_and_neighbours(pos, 40)
    off, idx = neighbour_lists(pos, h, mode="symmetric")
    nu = rng.uniform(0.5, 1.5, m) / m
    N = density_sum(pos, nu, h, off, idx, 0)
    n, u = N * rng.uniform(0.7, 1.0, m), rng.uniform(0.1, 1.0, m)
    P = EOS.pressure(n, u)
    cs = np.sqrt(EOS.sound_speed_sq(n, u))
    v = rng.normal(scale=0.2, size=(m, 3))
    K = rng.uniform(0.1, 1.0, m)
    dS, de, vsig = sr_hydro.forces(m, pos, nu, h, N, P, v, u, n, cs, K, np.zeros((m, 3, 3)),
                                   np.zeros(m, dtype=bool), np.zeros((m, 3, 3)),
                                   np.zeros((m, 3)), off, idx, 0, EOS.table, False,
                                   conduct_at_rest)
    E = 1.0 + u + P / n  # no reconstruction: the particles' own states
    for a in rng.choice(m, 40, replace=False):
        b = idx[off[a]:off[a + 1]]
        d = pos[a] - pos[b]  # r_a - r_b
        r = np.linalg.norm(d, axis=1)
        e = d / r[:, None]
        ga = (dw_dr_array(r, h[a]) / r)[:, None] * d
        gb = (dw_dr_array(r, h[b]) / r)[:, None] * d
        gbar = 0.5 * (ga + gb)
        pa, pb = P[a] / N[a] ** 2, P[b] / N[b] ** 2
        vpa, vpb = e @ v[a], np.sum(v[b] * e, axis=1)
        s_a = E[a] * vpa / np.sqrt(1 - vpa**2)  # S* = Gamma* E v_par
        s_b = E[b] * vpb / np.sqrt(1 - vpb**2)
        eps_a = s_a * vpa + (1 + u[a]) * np.sqrt(1 - vpa**2)
        eps_b = s_b * vpb + (1 + u[b]) * np.sqrt(1 - vpb**2)
        sig = np.maximum(_max_speed_twin(vpa, v[a] @ v[a], cs[a]),
                         _max_speed_twin(vpb, np.sum(v[b] ** 2, axis=1), cs[b]))
        kn = 0.5 * (K[a] + K[b]) / (0.5 * (N[a] + N[b]))
        pi = -kn * sig * (s_a - s_b)
        if conduct_at_rest:
            om = -kn * sig * (eps_a - eps_b)
        else:
            sig_u = np.abs(np.sum((v[a] - v[b]) * e, axis=1))
            om = -kn * (sig * (eps_a - eps_b - (u[a] - u[b])) + sig_u * (u[a] - u[b]))
        dS_ref = -np.sum(nu[b, None] * (pa * ga + pb[:, None] * gb + pi[:, None] * gbar), axis=0)
        de_ref = -np.sum(nu[b] * (pa * np.sum(v[b] * ga, axis=1) + pb * (gb @ v[a])
                                  + om * np.sum(e * gbar, axis=1)))
        np.testing.assert_allclose(dS[a], dS_ref, rtol=1e-10, atol=1e-12 * np.abs(dS).max())
        assert abs(de[a] - de_ref) <= 1e-10 * abs(de_ref) + 1e-12 * np.abs(de).max()
        assert vsig[a] == pytest.approx(sig.max(), rel=1e-12)
