"""Figures of the analysis stage. Each function returns a matplotlib Figure (Agg backend);
writing it is io's job (stages.io.figures.save_figure)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stages.physics import units  # noqa: E402


def star_profile_figure(star, extent=2.5):
    """Density, pressure, masses, lapse and conformal factor of a TOV star against isotropic
    radius, out to `extent` stellar radii (the exterior is vacuum Schwarzschild)."""
    rbar = np.linspace(0.0, extent * star.R_iso, 600)
    r_km = units.code_to_km(rbar)
    q = {k: star.at_isotropic_radius(rbar, k) for k in ("rho", "pressure", "alpha", "psi", "m", "m_b")}
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    ax = axes[0]
    ax.plot(r_km, units.density_code_to_cgs(q["rho"]), label=r"$\rho$")
    ax.set_ylabel(r"rest-mass density $\rho$ [g cm$^{-3}$]")
    ax2 = ax.twinx()
    ax2.plot(r_km, units.pressure_code_to_cgs(q["pressure"]), "C1--")
    ax2.set_ylabel(r"pressure $P$ [dyn cm$^{-2}$]", color="C1")
    axes[1].plot(r_km, q["m"], label="gravitational $m$")
    axes[1].plot(r_km, q["m_b"], "--", label="baryon $m_b$")
    axes[1].set_ylabel(r"enclosed mass [M$_\odot$]")
    axes[1].legend(loc="lower right")
    axes[2].plot(r_km, q["alpha"], label=r"lapse $\alpha$")
    axes[2].plot(r_km, q["psi"], label=r"conformal factor $\psi$")
    axes[2].legend(loc="center right")
    for a in axes:
        a.axvline(units.code_to_km(star.R_iso), color="0.6", lw=0.8, ls=":")
        a.set_xlabel("isotropic radius [km]")
        a.grid(alpha=0.3)
    fig.suptitle(f"TOV star, EOS {star.eos.name}: M = {star.M:.5f} Msun, M_b = {star.M_b:.5f} Msun, "
                 f"R = {units.code_to_km(star.R):.3f} km (areal), R_iso = "
                 f"{units.code_to_km(star.R_iso):.3f} km")
    fig.tight_layout()
    return fig


def mass_radius_figure(eos_name, R, M, i_max):
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    r_km = units.code_to_km(R)
    ax.plot(r_km[: i_max + 1], M[: i_max + 1], "C0-", label="stable branch")
    ax.plot(r_km[i_max:], M[i_max:], "C0:", label="unstable branch")
    ax.plot(r_km[i_max], M[i_max], "ko", label=f"M_max = {M[i_max]:.4f}")
    ax.set_xlabel("circumferential radius R [km]")
    ax.set_ylabel(r"gravitational mass M [M$_\odot$]")
    ax.set_title(f"mass-radius sequence, EOS {eos_name}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def particle_star_figure(star, particles):
    """Particle densities N*_SPH against the TOV profile, their relative error, and the
    enclosed baryon number against the TOV M_b(<r)."""
    from stages.initial_data.tov import StarTarget

    target = StarTarget(star)
    pos = particles["position"]
    r = np.linalg.norm(pos, axis=1)
    rk = units.code_to_km(r)
    rline = np.linspace(0.0, 1.05 * star.R_iso, 400)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(rk, particles["N_star"], ".", ms=1, color="C0", alpha=0.5, label="particles (SPH)")
    ax.plot(units.code_to_km(rline), target.density(np.c_[rline, 0 * rline, 0 * rline]), "k-",
            lw=1, label=r"TOV $\psi^6 n$")
    ax.set_ylabel(r"computing-frame density $N^*$ [code units]")
    ax.legend()
    with np.errstate(divide="ignore", invalid="ignore"):
        err = particles["N_star"] / target.density(pos) - 1.0
    axes[1].plot(rk, err, ".", ms=1, color="C1", alpha=0.5)
    axes[1].set_ylim(-0.1, 0.1)
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].set_ylabel(r"$N^*_{SPH}/N^*_{TOV} - 1$")
    o = np.argsort(r)
    axes[2].plot(rk[o], np.cumsum(particles["baryon_number"][o]), label="particles")
    axes[2].plot(units.code_to_km(rline), star.M_b * target.enclosed_fraction(rline), "k--", lw=1,
                 label=r"TOV $M_b(<r)$")
    axes[2].set_ylabel(r"enclosed baryon mass [M$_\odot$]")
    axes[2].legend()
    for a in axes:
        a.axvline(units.code_to_km(star.R_iso), color="0.6", lw=0.8, ls=":")
        a.set_xlabel("isotropic radius [km]")
        a.grid(alpha=0.3)
    fig.suptitle(f"{r.size} SPH particles on the TOV star (EOS {star.eos.name}, M = {star.M:.4f})")
    fig.tight_layout()
    return fig


def gw_figure(result):
    """r h+ and r hx of the observer, the amplitude |r h^{lm}| of each mode and its
    instantaneous frequency (kHz, where the amplitude is at least 10 % of its peak; not for
    real-like modes, whose phase jumps at every zero) from a
    stages.analyze.gw_report.GWResult."""
    rep = result.report
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    ob = rep["observer"]
    axes[0].plot(result.t, result.h_plus, label=r"$r h_+$")
    axes[0].plot(result.t, result.h_cross, label=r"$r h_\times$")
    axes[0].set_ylabel(r"$r h$ [M$_\odot$]")
    axes[0].set_title(rf"observer at $\theta$ = {ob['theta']:.3g}, $\phi$ = {ob['phi']:.3g}; "
                      f"{rep['source']}, extrapolation {rep['extrapolation']}")
    axes[0].legend(loc="upper left")
    for h in result.strain:
        axes[1].plot(h.t, h.amplitude, label=h.label)
        if not h.is_real_like:
            ok = h.reliable()
            axes[2].plot(h.t[ok], units.frequency_code_to_khz(h.frequency[ok]), ".", ms=1.5,
                         label=h.label)
    axes[1].set_ylabel(r"$|r h^{lm}|$ [M$_\odot$]")
    axes[1].legend(loc="upper left", ncol=4, fontsize="small")
    axes[2].set_ylabel(r"$\omega/2\pi = -\dot\phi/2\pi$ [kHz]")
    axes[2].set_xlabel(result.time_label)
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig
