"""Special-relativistic SPH as an evolution system: state, right-hand side, dissipation steering.

The state is (x, S, e_hat) per particle plus the dissipation parameter K, which is steered
once per step, not per stage (METHOD.md 2.4). One evaluation builds the periodic images, the
tree and the neighbour lists once and reuses them in every particle loop of that evaluation
(DESIGN.md): exact-neighbour smoothing lengths, density, con2prim, gradients, forces. Without
periodic images (every GR scene) h and the lists come from Verlet lists kept from evaluation
to evaluation (stages.particles.neighbours.VerletLists): the same h and lists, bit for bit,
with a tree search only when the particles have moved further than the skin allows.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from stages.errors import SimulationError  # noqa: F401  (re-exported for the driver and CLI)
from stages.evolve import con2prim as c2p
from stages.evolve import sr_hydro
from stages.particles.density import density_sum
from stages.particles.neighbours import (
    VerletLists,
    build_tree,
    neighbour_lists,
    smoothing_lengths_and_neighbours,
)
from stages.particles.periodic import images, wrap
from stages.physics import eos as eosmod
from stages.physics.kernels import DEFAULT_NEIGHBOURS, kernel_id


@dataclass
class HydroParams:
    kernel: str = "wendland_c6"
    neighbours: int = 0  # 0: the kernel's default
    gradients: str = "matrix"
    reconstruction: bool = True
    conduction: str = "signal"  # speed of the u part of the dissipation: "signal" | "velocity"
    K_max: float = 1.0
    K_min: float = 0.1
    eps0: float = 1e-4
    eps1: float = 5e-2
    decay_time: float = 30.0  # in units of h/c_s
    courant: float = 0.2
    tol: float = 1e-10
    max_it: int = 100

    @property
    def n_nb(self):
        return self.neighbours or DEFAULT_NEIGHBOURS[self.kernel]


@dataclass
class State:
    """Evolved per-particle variables (and what the next step needs to continue bitwise)."""

    x: np.ndarray  # (n,3) positions
    S: np.ndarray  # (n,3) canonical momentum per baryon
    e: np.ndarray  # (n,)  canonical energy per baryon
    K: np.ndarray  # (n,)  dissipation parameter
    nu: np.ndarray  # (n,)  baryon numbers
    ids: np.ndarray  # (n,) int64
    t: float = 0.0
    step: int = 0
    p: np.ndarray = None  # (n,) last pressures: con2prim's first guess
    s_prev: np.ndarray = None  # (n,) pseudo-entropy at the previous step (trigger)
    dt_prev: float = 0.0
    h: np.ndarray = None  # (n,) last smoothing lengths (sets the image margin)


@dataclass
class Evaluation:
    """Everything one right-hand-side evaluation computed."""

    dx: np.ndarray
    dS: np.ndarray
    de: np.ndarray
    vsig: np.ndarray
    h: np.ndarray
    N: np.ndarray
    n: np.ndarray
    u: np.ndarray
    p: np.ndarray
    v: np.ndarray
    gamma: np.ndarray
    cs: np.ndarray
    floored: int
    failed: int
    timing: dict = field(default_factory=dict)
    metric: object = None  # the metric at the particles (None in flat space)
    ctx: tuple = None  # neighbour data shared by the two halves of an evaluation


class SRHydro:
    """Right-hand side of SR SPH in a periodic box (the Minkowski scene builds nothing else)."""

    def __init__(self, eos, params, lo, hi, axes=(0, 1, 2)):
        self.eos = eos
        self.t = eos.table
        self.params = params
        self.kid = kernel_id(params.kernel)
        self.mode = sr_hydro.MATRIX if params.gradients == "matrix" else sr_hydro.KERNEL
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.axes = tuple(axes)
        self.lists = VerletLists(params.n_nb)  # reused between evaluations without images
        # pseudo-entropy exponent: the thermal index of a thermal EOS, else the cold one
        self.gamma_s = self.t[1] if int(self.t[0]) != eosmod.BAROTROPIC else None

    def _neighbours(self, x, h_guess):
        """Images, tree, exact-neighbour h and symmetric lists, once per evaluation; without
        images the Verlet lists give the same h and lists, searching only when they expire."""
        if not self.axes:
            h, off, idx = self.lists(x, h_guess)
            return x, np.arange(len(x)), h, off, idx
        margin = 2.2 * float(np.max(h_guess))
        while True:
            try:
                ext, src = images(x, self.lo, self.hi, self.axes, margin)
            except ValueError as err:
                raise SimulationError(str(err)) from None
            tree = build_tree(ext)
            # the last evaluation's h seeds a ball query: same result, half the cost of the k-NN heap
            h, _, _ = smoothing_lengths_and_neighbours(ext, self.params.n_nb, tree, n_query=len(x),
                                                       h_guess=h_guess)
            if 2.0 * np.max(h) < margin:
                break
            margin = 2.3 * float(np.max(h))
        h_ext = h[src]  # images carry their source's smoothing length exactly
        off, idx = neighbour_lists(ext, h_ext, tree, mode="symmetric", n_query=len(x))
        return ext, src, h_ext, off, idx

    def primitives(self, state):
        """Neighbours, density and con2prim at `state`: the first half of an evaluation."""
        n_real = len(state.x)
        t0 = time.perf_counter()
        x = wrap(state.x.copy(), self.lo, self.hi, self.axes)
        ext, src, h, off, idx = self._neighbours(x, state.h)
        t1 = time.perf_counter()
        nu = state.nu[src]
        N = density_sum(ext, nu, h, off, idx, self.kid)
        t2 = time.perf_counter()
        n, u, p, v, gam, status, metric = self._recover(x, N, state)
        failed = int(np.count_nonzero(status == c2p.FAILED))
        cs = np.sqrt(np.maximum(self.eos.sound_speed_sq(n, u), 0.0)) if failed == 0 else np.zeros(n_real)
        t3 = time.perf_counter()
        mtime = getattr(metric, "timing", {})  # the metric at the particles, timed apart
        return Evaluation(
            dx=None, dS=None, de=None, vsig=None, h=h[:n_real].copy(), N=N, n=n, u=u, p=p, v=v,
            gamma=gam, cs=cs, floored=int(np.count_nonzero(status == c2p.FLOORED)), failed=failed,
            timing={"neighbours": t1 - t0, "density": t2 - t1, "pairs": int(off[n_real]),
                    **mtime, "con2prim": t3 - t2 - mtime.get("metric", 0.0)},
            ctx=(ext, src, h, off, idx, nu), metric=metric)

    def _recover(self, x, N, state):
        """(n, u, P, v, Lorentz factor, status, metric) from the conserved variables."""
        m = len(N)
        n, u, v, gam = np.zeros(m), np.zeros(m), np.zeros((m, 3)), np.ones(m)
        p = state.p.copy()
        status = np.zeros(m, dtype=np.int64)
        c2p.recover(N, state.S, state.e, state.p, self.t, self.params.tol, self.params.max_it,
                    n, u, p, v, gam, status)
        return n, u, p, v, gam, status, None

    def _pressure_weight(self, ev):
        """The factor of P in the pressure terms: sqrt(-g) (METHOD.md 2.3), 1 in flat space."""
        return None

    def _sources(self, ev):
        """Add the terms that do not come from particle pairs (gravity) to ev.dS, ev.de."""

    def derivatives(self, ev, K):
        """Gradients and forces: completes `ev` (from primitives) with dx, dS, de and v_sig."""
        ext, src, h, off, idx, nu = ev.ctx
        m = len(ev.N)
        t0 = time.perf_counter()
        N_e, v_e, u_e = ev.N[src], ev.v[src], ev.u[src]
        cmat, use_matrix, grad_v, grad_u = sr_hydro.gradients(
            m, ext, nu / N_e, h, off, idx, self.kid, self.mode, v_e, u_e)
        cmat = cmat[:m][src]
        use_matrix = use_matrix[:m][src]
        t1 = time.perf_counter()
        wp = self._pressure_weight(ev)
        pw = ev.p if wp is None else ev.p * wp
        ev.dS, ev.de, ev.vsig = sr_hydro.forces(
            m, ext, nu, h, N_e, pw[src], v_e, u_e, ev.n[src], ev.cs[src], K[src], cmat,
            use_matrix, grad_v[src], grad_u[src], off, idx, self.kid, self.t,
            self.params.reconstruction, self.params.conduction == "signal")
        t2 = time.perf_counter()
        self._sources(ev)
        ev.dx = ev.v.copy()
        ev.timing |= {"gradients": t1 - t0, "forces": t2 - t1, "sources": time.perf_counter() - t2}
        ev.ctx = None  # release the neighbour lists
        return ev

    def evaluate(self, state, K):
        ev = self.primitives(state)
        if ev.failed:
            return ev
        return self.derivatives(ev, K)

    # --- dissipation steering (Rosswog 2020a entropy trigger; METHOD.md 2.4) -----------------
    def pseudo_entropy(self, ev):
        if self.gamma_s is None:
            return None
        return ev.p / ev.n**self.gamma_s

    def steer(self, state, ev, dt):
        """New K from the entropy change over the last step: instant rise to K_max S(x),
        exponential decay towards K_min over decay_time h/c_s."""
        par = self.params
        s_now = self.pseudo_entropy(ev)
        tau = ev.h / np.maximum(ev.cs, 1e-30)
        K = state.K
        if s_now is not None and state.s_prev is not None and state.dt_prev > 0.0:
            rate = np.abs(s_now - state.s_prev) / np.abs(state.s_prev) * tau / state.dt_prev
            with np.errstate(divide="ignore"):
                xx = np.clip((np.log(rate) - math.log(par.eps0)) / (math.log(par.eps1) - math.log(par.eps0)),
                             0.0, 1.0)
            K_des = par.K_max * xx**3 * (10.0 - 15.0 * xx + 6.0 * xx * xx)  # S(x) = 6x^5-15x^4+10x^3
            decayed = par.K_min + (K - par.K_min) * np.exp(-dt / (par.decay_time * tau))
            K = np.maximum(K_des, decayed)
        return K, s_now
