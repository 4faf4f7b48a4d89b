"""The ejecta analysis: the binding-energy identity, the criteria on particle sets whose unbound
part is known exactly, and a special-relativistic blast wave against its exact solution."""

import numpy as np
import pytest

from stages.analyze import ejecta
from stages.analyze.riemann_sr import enthalpy, solve
from stages.errors import UserInputError
from stages.evolve import con2prim as c2p
from stages.io.particle_file import write_particles
from stages.physics.eos import make_eos
from tests.physics.test_metric import four_metric, random_metric

EOS = make_eos("ideal_gas", gamma=5 / 3, K=0.0)
BOX = (np.full(3, -50.0), np.full(3, 50.0), ())


def theta_of(g, v):
    """U^0 = 1/sqrt(-g_mn v^m v^n), v^m = (1, v), straight from the 4-metric."""
    return np.array([1.0 / np.sqrt(-(np.r_[1.0, va] @ four_metric(ga) @ np.r_[1.0, va]))
                     for ga, va in zip(g, v, strict=True)])


def snapshot(n, u, v, nu, pos, ids=None, metric=None, extra=None):
    """Snapshot arrays with e_hat from the code's own prim -> cons (flat unless `metric`)."""
    n, u, v = (np.ascontiguousarray(q, dtype=float) for q in (n, u, v))
    if metric is None:
        _, _, e_hat = c2p.prim_to_cons(n, u, v, EOS.table)
        W = 1.0 / np.sqrt(1.0 - np.sum(v**2, axis=1))
    else:
        _, _, e_hat = c2p.prim_to_cons_metric(n, u, v, metric, EOS.table)
        W = metric[:, 0] * theta_of(metric, v)
    arrays = {"position": np.asarray(pos, dtype=float), "velocity": v, "baryon_number": nu,
              "density": n, "specific_internal_energy": u, "pressure": EOS.pressure(n, u),
              "lorentz_factor": W, "e_hat": e_hat,
              "id": np.arange(len(n), dtype=np.int64) if ids is None else ids}
    if metric is not None:
        arrays["lapse"] = metric[:, 0].copy()
    return arrays | (extra or {})


def write(path, arrays, time=0.0, step=0):
    write_particles(path, "snapshot", arrays, EOS.to_attrs(), BOX, time, step)
    return path


def directions(thetas_deg):
    t = np.radians(thetas_deg)
    return np.c_[np.sin(t), np.zeros_like(t), np.cos(t)]


# --- the identity -h u_t = e_hat + alpha P/(n W) -------------------------------------------

def test_binding_factor_is_minus_u_t_in_special_relativity():
    """Flat space: -u_t = W exactly, recovered from the e_hat of prim_to_cons (Rosswog 2010)."""
    rng = np.random.default_rng(3)
    m = 500
    n, u = 10 ** rng.uniform(-4, 2, m), 10 ** rng.uniform(-8, 1, m)
    d = rng.normal(size=(m, 3))
    v = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0, 0.99, m)[:, None]
    a = snapshot(n, u, v, np.ones(m), d)
    minus_ut, minus_hut = ejecta.binding_factors(a)
    np.testing.assert_allclose(minus_ut, a["lorentz_factor"], rtol=2e-15)
    np.testing.assert_allclose(minus_hut, (1 + u + a["pressure"] / n) * a["lorentz_factor"],
                               rtol=2e-15)


def test_binding_factor_is_minus_h_u_t_in_a_general_metric():
    """Lapse, shift and a non-diagonal spatial metric: e_hat + alpha P/(n W) equals -E U_0 with
    U_0 = g_0m U^m computed from the 4-metric, so the lapse alone suffices."""
    rng = np.random.default_rng(5)
    m = 300
    g = random_metric(rng, m)
    n, u = 10 ** rng.uniform(-4, 0, m), 10 ** rng.uniform(-6, 0, m)
    V = rng.normal(size=(m, 3))
    V *= (rng.uniform(0, 0.9, m) / np.sqrt(np.einsum("ai,aij,aj->a", V, g[:, 4:][:, c2p.metric.SYM], V)))[:, None]
    v = g[:, :1] * V - g[:, 1:4]
    a = snapshot(n, u, v, np.ones(m), v, metric=g)
    theta = theta_of(g, v)
    u_0 = np.array([(four_metric(ga) @ (th * np.r_[1.0, va]))[0]
                    for ga, va, th in zip(g, v, theta, strict=True)])
    E = 1 + u + a["pressure"] / n
    minus_ut, minus_hut = ejecta.binding_factors(a)
    np.testing.assert_allclose(minus_hut, -E * u_0, rtol=1e-13)
    np.testing.assert_allclose(minus_ut, -u_0, rtol=1e-13)


# --- particle sets with a known unbound part ------------------------------------------------

def flat_set():
    """Four groups in flat space (ideal gas 5/3): cold at rest, hot at rest (bound as a
    geodesic, unbound by Bernoulli), cold at 0.52 c (unbound by both), cold at 5e-4 c."""
    groups = [  # (count, u, speed, nu, polar angles of the positions)
        (5, 1e-9, 0.0, 0.01, [30] * 5),
        (4, 0.5, 0.0, 0.02, [60] * 4),
        (3, 1e-9, 0.52, 0.03, [5, 95, 175]),
        (2, 1e-9, 5e-4, 0.04, [120] * 2)]
    cols = {k: [] for k in ("u", "v", "nu", "pos", "ye")}
    rng = np.random.default_rng(11)
    for i, (k, u, speed, nu, th) in enumerate(groups):
        d = rng.normal(size=(k, 3))
        cols["u"] += [u] * k
        cols["v"] += list(d / np.linalg.norm(d, axis=1)[:, None] * speed)
        cols["nu"] += [nu] * k
        cols["pos"] += list(10.0 * directions(th))
        cols["ye"] += [0.1 * (i + 1)] * k
    nu = np.array(cols["nu"])
    return snapshot(np.ones(len(nu)), np.array(cols["u"]), np.array(cols["v"]), nu,
                    np.array(cols["pos"]), extra={"Ye": np.array(cols["ye"])})


def test_known_unbound_masses_in_flat_space(tmp_path):
    path = write(tmp_path / "snap_000000.h5", flat_set(), time=2.0, step=7)
    rep = ejecta.analyse(path, v_min=1e-3).report
    # geodesic: only the 3 fast particles (the 5e-4 c pair is below the floor)
    assert rep["M_ej_geodesic"] == pytest.approx(3 * 0.03, rel=1e-14)
    assert rep["n_unbound"] == rep["n_unbound_geodesic"] == 3
    assert rep["v_ej_mean"] == pytest.approx(0.52, rel=1e-13)  # v_inf = |v| in flat space
    # Bernoulli adds the hot gas at rest, whose enthalpy h = 1 + Gamma u could unbind it
    assert rep["M_ej_bernoulli"] == pytest.approx(4 * 0.02 + 3 * 0.03, rel=1e-14)
    assert rep["n_unbound_bernoulli"] == 7
    assert rep["time"] == 2.0 and rep["step"] == 7 and rep["lapse"].startswith("none")
    h_hot, W = 1 + 5 / 3 * 0.5, 1 / np.sqrt(1 - 0.52**2)
    v_hot = np.sqrt(1 - 1 / h_hot**2)
    v_fast = np.sqrt(1 - 1 / ((1 + 5 / 3 * 1e-9) * W) ** 2)
    ber = ejecta.analyse(path, criterion="bernoulli", v_min=1e-3).report
    assert ber["v_ej_mean"] == pytest.approx((0.08 * v_hot + 0.09 * v_fast) / 0.17, rel=1e-13)
    assert ber["n_unbound"] == 7
    # histograms: mass per bin, geodesic v_inf all in [0.50, 0.55), one fast particle per
    # polar-angle bin 0, 9 and 17 (10 degree bins over [0, 180], not folded)
    v_hist = np.array(rep["histograms"]["v_inf"]["mass"])
    assert v_hist[10] == pytest.approx(0.09, rel=1e-14) and v_hist.sum() == pytest.approx(0.09)
    th_hist = np.array(rep["histograms"]["theta"]["mass"])
    assert np.flatnonzero(th_hist).tolist() == [0, 9, 17]
    np.testing.assert_allclose(th_hist[[0, 9, 17]], 0.03, rtol=1e-14)
    # the Ye tracer (picked up by name) of the geodesic ejecta is that of group 3
    assert rep["histograms"]["Ye"]["mean"] == pytest.approx(0.3, rel=1e-14)
    assert ber["histograms"]["Ye"]["mean"] == pytest.approx((0.08 * 0.2 + 0.09 * 0.3) / 0.17)


def test_velocity_floor_separates_round_off_from_motion(tmp_path):
    """With the default floor (1e-6 c) the slow pair (5e-4 c) counts, while gas at rest, whose
    -u_t is 1 only to round-off, stays bound."""
    path = write(tmp_path / "snap_000000.h5", flat_set())
    rep = ejecta.analyse(path).report
    assert rep["v_min"] == ejecta.V_MIN == 1e-6
    assert rep["n_unbound_geodesic"] == 5
    assert rep["M_ej_geodesic"] == pytest.approx(0.09 + 0.08, rel=1e-14)
    # the cold gas at rest has h - 1 = 1.7e-9, v_inf = 5.8e-5 > 1e-6: Bernoulli-unbound too
    assert rep["n_unbound_bernoulli"] == 14


def test_lapse_binds_gas_at_rest_and_the_threshold_is_w_one_over_alpha(tmp_path):
    """Cold gas (u = 0, h = 1) with lapse 0.8 and no shift: -u_t = alpha W, so a particle at
    rest is bound and unbound exactly when W > 1/alpha = 1.25."""
    alpha, psi4 = 0.8, 1.3
    W = np.array([1.0, 1.2, 1.24, 1.26, 2.0])
    m = len(W)
    g = np.zeros((m, 10))
    g[:, 0], g[:, [4, 7, 9]] = alpha, psi4
    # the Eulerian speed sqrt(1 - 1/W^2) along x is alpha sqrt(gamma_xx) v^x with no shift
    v = np.zeros((m, 3))
    v[:, 0] = alpha * np.sqrt(1 - 1 / W**2) / np.sqrt(psi4)
    nu = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    a = snapshot(np.ones(m), np.zeros(m), v, nu, np.eye(3)[[0, 1, 2, 0, 1]], metric=g)
    np.testing.assert_allclose(a["lorentz_factor"], W, rtol=1e-14)
    np.testing.assert_allclose(ejecta.binding_factors(a)[0], alpha * W, rtol=1e-14)
    rep = ejecta.analyse(write(tmp_path / "snap_000000.h5", a)).report
    assert rep["lapse"] == "from the snapshot"
    assert rep["n_unbound"] == 2 and rep["M_ej_geodesic"] == pytest.approx(0.9, rel=1e-14)
    assert rep["M_ej_bernoulli"] == rep["M_ej_geodesic"]  # h = 1: the criteria agree
    v_inf = np.sqrt(1 - 1 / (alpha * W[3:]) ** 2)
    assert rep["v_ej_mean"] == pytest.approx(np.dot(nu[3:], v_inf) / 0.9, rel=1e-13)


def test_time_series_and_origin_by_id(tmp_path):
    """Three snapshots; in the last the particles are reordered and moved, and a known subset
    is unbound: the series has each snapshot's mass, and the origin finds the ejecta's first
    positions by id, not by row."""
    rng = np.random.default_rng(2)
    m = 40
    pos0 = rng.uniform(-10, 10, (m, 3))
    nu = rng.uniform(0.5, 1.5, m) * 1e-3
    run = tmp_path / "run"
    run.mkdir()
    speeds = {0: np.zeros(m), 1: np.where(np.arange(m) < 5, 0.3, 0.0),
              2: np.where(np.arange(m) < 12, 0.4, 0.0)}
    for k, speed in speeds.items():
        order = rng.permutation(m) if k == 2 else np.arange(m)
        v = np.zeros((m, 3))
        v[:, 2] = speed
        a = snapshot(np.ones(m), np.full(m, 1e-9), v[order], nu[order],
                     (pos0 + k * v)[order], ids=np.arange(m, dtype=np.int64)[order])
        write(run / f"snap_{10 * k:06d}.h5", a, time=float(k), step=10 * k)
    rep = ejecta.analyse(run).report
    s = rep["series"]
    assert s["time"] == [0.0, 1.0, 2.0] and s["step"] == [0, 10, 20]
    np.testing.assert_allclose(s["M_ej_geodesic"], [0.0, nu[:5].sum(), nu[:12].sum()],
                               rtol=1e-14)
    assert s["v_ej_mean"][0] != s["v_ej_mean"][0]  # NaN (JSON null) without ejecta
    o = rep["origin"]
    assert o["n_ejecta"] == o["n_found"] == 12 and o["time"] == 0.0
    r0 = np.linalg.norm(pos0, axis=1)
    assert o["r_mean"] == pytest.approx(np.dot(nu[:12], r0[:12]) / nu[:12].sum(), rel=1e-14)
    assert np.sum(o["histogram_r"]["mass"]) == pytest.approx(nu[:12].sum(), rel=1e-14)
    # every second snapshot: the first and the last are always kept
    assert ejecta.analyse(run, every=5).report["series"]["time"] == [0.0, 2.0]


def test_bad_input_is_one_sentence(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserInputError, match="holds no snapshot"):
        ejecta.analyse(tmp_path / "empty")
    with pytest.raises(UserInputError, match="neither a run directory"):
        ejecta.analyse(tmp_path / "missing")
    path = write(tmp_path / "snap_000000.h5", flat_set())
    with pytest.raises(UserInputError, match="no per-particle float dataset 'Xe'.*Ye"):
        ejecta.analyse(path, tracers=("Xe",))
    with pytest.raises(UserInputError, match="v_min"):
        ejecta.analyse(path, v_min=1.0)
    foreign = tmp_path / "foreign.h5"
    foreign.write_bytes(b"not an HDF5 file")
    with pytest.raises(UserInputError, match="not a readable HDF5"):
        ejecta.analyse(foreign)


# --- a special-relativistic blast wave (Marti & Mueller problem 1) ---------------------------

@pytest.fixture(scope="module")
def blast(tmp_path_factory):
    """The shock-tube scene, 32 planes per unit length (5308 particles), to t = 0.3 with
    snapshots every 0.1 (about 10 s on one core)."""
    from stages.evolve.driver import Run
    from tests.evolve.test_shocktube_run import MM1, make_initial, scene

    tmp = tmp_path_factory.mktemp("blast")
    initial = make_initial(tmp, *MM1, nx=32)
    Run.from_initial(scene("scene.t_end=0.3", "output.snapshot_every=0.1"), initial,
                     tmp / "run").run()
    return tmp / "run"


def exact_ejecta(t, box, v_min, points=400001):
    """(mass, sum of mass * v_inf) that each criterion finds unbound in the exact solution,
    integrated over the periodic box: rest mass D = rho W per unit length times the cross
    section. The box holds a second, mirrored interface at x = hi = lo; until the waves of the
    two meet (t < 0.6), the flow at distance s from it is that at distance s from x = 0."""
    (lo, hi), area = (box[0][0], box[1][0]), np.prod(box[1][1:] - box[0][1:])
    x = np.linspace(lo, hi, points)
    mirrored = np.where(x > hi / 2, hi - x, np.where(x < lo / 2, lo - x, x))
    gamma = 5 / 3
    rho, p, v = solve((10.0, 40 / 3, 0.0), (1.0, 1e-6, 0.0), gamma).sample(mirrored, t)
    W = 1 / np.sqrt(1 - v**2)
    dm = area * rho * W * (x[1] - x[0])
    out = {}
    for name, factor in (("geodesic", W), ("bernoulli", enthalpy(rho, p, gamma) * W)):
        m = ejecta.unbound_mask(factor, v_min)
        out[name] = (dm[m].sum(), np.dot(dm[m], ejecta.terminal_speed(factor[m])))
    return out


def test_blast_wave_ejecta_momentum_converges(blast):
    """Geodesic criterion, default floor: in flat space v_inf = |v|, so sum(nu v_inf) over the
    unbound is the exact integral of D |v| over the moving region. SPH spreads the wave fronts
    over a few smoothing lengths, so the error falls as h/t: measured -2.75 % at t = 0.1,
    -1.35 % at 0.2, -0.51 % at 0.3."""
    from stages.io.particle_file import read_particles

    rep = ejecta.analyse(blast).report
    s = rep["series"]
    box = read_particles(ejecta.snapshot_paths(blast)[-1])[2]
    err = []
    for t, m, v in zip(s["time"][1:], s["M_ej_geodesic"][1:], s["v_ej_mean"][1:], strict=True):
        mv_exact = exact_ejecta(t, box, ejecta.V_MIN)["geodesic"][1]
        err.append(m * v / mv_exact - 1)
    assert s["time"] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert abs(err[-1]) < 0.015
    assert abs(err[-1]) < 0.5 * abs(err[0])


def test_blast_wave_unbound_mass_above_the_precursor(blast):
    """Ahead of the rarefaction head and the shock, SPH carries a precursor (|v| up to 0.02 c a
    few h ahead of the head, decaying over ~10 h) that the exact solution does not have, and
    that any floor below it counts. Above it (v_min = 0.03 c, applied to both), unbound mass
    and mean v_inf agree with the exact solution to the resolution: the dense gas starts to move
    one lattice plane at a time (162 particles, 0.099, i.e. 7 % of the moving mass at t = 0.3),
    so the count changes in such steps as the waves advance. Measured at t = 0.3:
    geodesic M +1.5 %, v -2.9 %; Bernoulli M +2.9 %, v -1.8 %."""
    from stages.io.particle_file import read_particles

    box = read_particles(ejecta.snapshot_paths(blast)[-1])[2]
    exact = exact_ejecta(0.3, box, 0.03)
    for criterion, tol_m, tol_v in (("geodesic", 0.04, 0.06), ("bernoulli", 0.06, 0.04)):
        rep = ejecta.analyse(blast, criterion=criterion, v_min=0.03).report
        m_exact, mv_exact = exact[criterion]
        assert rep["time"] == pytest.approx(0.3)
        assert rep[f"M_ej_{criterion}"] == pytest.approx(m_exact, rel=tol_m), criterion
        assert rep["v_ej_mean"] == pytest.approx(mv_exact / m_exact, rel=tol_v), criterion


def test_blast_wave_bernoulli_counts_all_hot_gas(blast):
    """Every particle has u > 0, so h > 1 and -h u_t > 1 even at rest: with the default floor
    the Bernoulli criterion counts the whole tube, as the exact solution does; its mean v_inf
    (mostly the hot gas at rest, v_inf = sqrt(1 - 1/h^2) = 0.973 on the left) agrees to the
    heating of the cold gas ahead of the shock, measured +1.0 %."""
    from stages.io.particle_file import read_particles

    rep = ejecta.analyse(blast, criterion="bernoulli").report
    box = read_particles(ejecta.snapshot_paths(blast)[-1])[2]
    m_exact, mv_exact = exact_ejecta(0.3, box, ejecta.V_MIN)["bernoulli"]
    assert rep["M_ej_bernoulli"] == rep["M_total"]
    assert m_exact == pytest.approx(rep["M_total"], rel=1e-4)
    assert rep["v_ej_mean"] == pytest.approx(mv_exact / m_exact, rel=0.025)
