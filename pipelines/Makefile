# Scene pipelines. Each runs the stages from the command line, as a user would, and writes
# under out/. Run from the repository root as `make -C pipelines TARGET` (after `make test`
# or `make demo` has created ../.venv).
BIN := $(abspath ../.venv/bin)
OUT := out
export PATH := $(BIN):$(PATH)

.PHONY: demo demo-shocktube demo-cowling demo-gw tov-star tov-particles shocktube stress bench bench-tov bench-apm bench-sph \
	tov-cowling cowling-stress bench-cowling bench-coupled \
	bssn-robust bssn-linear-wave bssn-gauge-wave bssn-puncture bench-bssn bench-bns gw-teukolsky \
	bns-lorene-reference tov-dynamic tov-dynamic-subcycled apm-transient tov-unstable tov-collapse tov-migration \
	bns-merger

# The most complete pipeline that works today: the standard test star (Font et al. 2002),
# 1e5 APM particles on it, the SLy mass-radius sequence, the special-relativistic shock
# tube (Marti & Mueller problem 1 at nx = 80), the star's radial oscillation in the
# Cowling approximation (4000 particles, 2 ms), compared with REFERENCES.md and METHOD.md 11.2,
# and BSSN: the gauge wave's convergence order and a puncture's first 20 M.
demo: tov-star tov-particles demo-shocktube demo-cowling demo-bssn demo-gw
	sphincs-id sequence --eos SLy --json --plot $(OUT)/demo/sly_mass_radius.png > $(OUT)/demo/sly_sequence.json
	python scripts/headline.py $(OUT)/demo

demo-shocktube:
	@mkdir -p $(OUT)/demo
	sphincs-id shocktube $(MM1) --nx 80 -o $(OUT)/demo/tube.h5
	sphincs-evolve scenes/shocktube.toml --initial $(OUT)/demo/tube.h5 --out $(OUT)/demo/tube_run --force
	sphincs-analyze shocktube $(OUT)/demo/tube_run --json --plot $(OUT)/demo/tube.png > $(OUT)/demo/tube.json

demo-cowling:
	@mkdir -p $(OUT)/demo
	sphincs-id tov $(STAR) --particles 4000 --neighbours 100 -o $(OUT)/demo/cowling_star.h5
	sphincs-evolve scenes/tov-cowling.toml --initial $(OUT)/demo/cowling_star.h5 --out $(OUT)/demo/cowling_run --force
	sphincs-analyze modes $(OUT)/demo/cowling_run --json --t-min "$(COWLING_TMIN)" --plot $(OUT)/demo/cowling_spectrum.png > $(OUT)/demo/cowling.json
	sphincs-analyze run $(OUT)/demo/cowling_run --json > $(OUT)/demo/cowling_health.json

# BSSN: the gauge wave at two resolutions (2 crossing times) and a puncture on 5 levels for 20 M
demo-bssn:
	@mkdir -p $(OUT)/demo
	sphincs-evolve scenes/bssn-gauge-wave.toml scene.t_end=2 --out $(OUT)/demo/gw_50 --force
	sphincs-evolve scenes/bssn-gauge-wave.toml scene.t_end=2 grid.points_per_level=100 --out $(OUT)/demo/gw_100 --force
	sphincs-analyze constraints $(OUT)/demo/gw_50 $(OUT)/demo/gw_100 --json --plot $(OUT)/demo/bssn_gauge_wave.png > $(OUT)/demo/bssn_gw.json
	sphincs-evolve scenes/bssn-puncture.toml scene.t_end=20 grid.levels=5 grid.points_per_level=24 grid.outer_boundary=48 vacuum.mass_radius=40 --out $(OUT)/demo/bh --force
	sphincs-analyze constraints $(OUT)/demo/bh --json --plot $(OUT)/demo/bssn_puncture.png > $(OUT)/demo/bssn_bh.json
	sphincs-analyze horizons $(OUT)/demo/bh --json --plot $(OUT)/demo/bssn_puncture_horizon.png > $(OUT)/demo/bh_horizon.json
	sphincs-evolve scenes/bssn-puncture.toml scene.t_end=0 vacuum.data=\'kerr-schild\' vacuum.spin=0.6 vacuum.mass_radius=0 \
	  grid.levels=2 grid.points_per_level=32 grid.outer_boundary=8 grid.symmetry=\'bitant\' horizons.guess_radius=2.5 --out $(OUT)/demo/kerr --force
	sphincs-analyze horizons $(OUT)/demo/kerr --json > $(OUT)/demo/kerr_horizon.json

# Gravitational waves: Teukolsky's quadrupole wave at the coarsest pipeline resolution, its
# strain at infinity against the analytic peak
demo-gw:
	@mkdir -p $(OUT)/demo
	sphincs-evolve scenes/gw-teukolsky.toml grid.points_per_level=60 --out $(OUT)/demo/teukolsky --force
	sphincs-analyze gw $(OUT)/demo/teukolsky --json --modes 2,0 --plot $(OUT)/demo/gw_teukolsky.png > $(OUT)/demo/gw.json

tov-star:
	@mkdir -p $(OUT)/demo
	sphincs-id tov --eos polytrope --K 100 --gamma 2 --rho-c 1.28e-3 --json -o $(OUT)/demo/star.h5 > $(OUT)/demo/star.json
	sphincs-analyze id $(OUT)/demo/star.h5 --plot $(OUT)/demo/star_profile.png
	@echo "wrote $(OUT)/demo/star.h5 and $(OUT)/demo/star_profile.png"

# 1e5 SPH particles of equal baryon number on the Font et al. star (Wendland C6, 300 neighbours)
tov-particles: tov-star
	sphincs-id particles $(OUT)/demo/star.h5 --particles 100000 -o $(OUT)/demo/star_particles.h5
	sphincs-analyze id $(OUT)/demo/star_particles.h5 --json --plot $(OUT)/demo/star_particles.png > $(OUT)/demo/particles.json

# Marti & Mueller problem 1 (p_L = 40/3, whose exact solution REFERENCES.md quotes) at three
# resolutions: set-up, evolution, analysis, then the convergence summary.
TUBE_NX ?= 40 80 160
MM1 := --left rho=10,p=13.333333333333334,v=0 --right rho=1,p=1e-6,v=0 --gamma 5/3
shocktube:
	@mkdir -p $(OUT)/shocktube
	for nx in $(TUBE_NX); do \
	  sphincs-id shocktube $(MM1) --nx $$nx -o $(OUT)/shocktube/tube_$$nx.h5 && \
	  /usr/bin/env time -f %e -o $(OUT)/shocktube/wall_$$nx.txt \
	    sphincs-evolve scenes/shocktube.toml --initial $(OUT)/shocktube/tube_$$nx.h5 \
	      --out $(OUT)/shocktube/run_$$nx --force && \
	  sphincs-analyze shocktube $(OUT)/shocktube/run_$$nx --json \
	    --plot $(OUT)/shocktube/tube_$$nx.png > $(OUT)/shocktube/analysis_$$nx.json || exit 1; \
	done
	python scripts/shocktube_summary.py results/shocktube.json \
	  $(foreach nx,$(TUBE_NX),$(nx):$(OUT)/shocktube/analysis_$(nx).json:$(OUT)/shocktube/wall_$(nx).txt)
	python bench/update_readme.py ../README.md results

# The Font et al. star in the Cowling approximation at three resolutions: APM particles,
# evolution in the frozen metric for 2 ms, mode frequencies against the linear Cowling values,
# then the work-precision summary (results/tov-cowling.json, README table).
COWLING_N ?= 4000 8000 16000
# the first 0.3 ms hold the particle surface settling from the APM state: not a mode
COWLING_TMIN ?= 0.3 ms
STAR := --eos polytrope --K 100 --gamma 2 --rho-c 1.28e-3
LORENE_OK := $(wildcard ../lorene/build/coal)
tov-cowling:
	@mkdir -p $(OUT)/cowling
	for n in $(COWLING_N); do \
	  sphincs-id tov $(STAR) --particles $$n --neighbours 100 -o $(OUT)/cowling/star_$$n.h5 && \
	  /usr/bin/env time -f %e -o $(OUT)/cowling/wall_$$n.txt \
	    sphincs-evolve scenes/tov-cowling.toml --initial $(OUT)/cowling/star_$$n.h5 \
	      --out $(OUT)/cowling/run_$$n --force && \
	  sphincs-analyze modes $(OUT)/cowling/run_$$n --json --t-min "$(COWLING_TMIN)" \
	    --plot $(OUT)/cowling/spectrum_$$n.png > $(OUT)/cowling/modes_$$n.json && \
	  sphincs-analyze run $(OUT)/cowling/run_$$n --json > $(OUT)/cowling/health_$$n.json || exit 1; \
	done
	python scripts/modes_summary.py results/tov-cowling.json \
	  "K = 100, Gamma = 2, rho_c = 1.28e-3 TOV star, Cowling approximation" \
	  $(foreach n,$(COWLING_N),$(n):$(OUT)/cowling/modes_$(n).json:$(OUT)/cowling/wall_$(n).txt:$(OUT)/cowling/health_$(n).json)
	python bench/update_readme.py ../README.md results

# Cowling stress: a radial kick of 2 % of c, and rho_c scaled by 1.2 without re-solving (the
# star is far from equilibrium); both must stay finite and bounded for the whole run.
STRESS_STAR_N ?= 4000
STRESS_T ?= 1 ms
cowling-stress:
	@mkdir -p $(OUT)/cowling-stress
	sphincs-id tov $(STAR) --particles $(STRESS_STAR_N) --neighbours 100 -o $(OUT)/cowling-stress/star.h5
	sphincs-evolve scenes/tov-cowling.toml --initial $(OUT)/cowling-stress/star.h5 --out $(OUT)/cowling-stress/kick --force perturbation.velocity_amplitude=0.02 scene.t_end="$(STRESS_T)"
	sphincs-analyze run $(OUT)/cowling-stress/kick --json > $(OUT)/cowling-stress/kick.json
	sphincs-evolve scenes/tov-cowling.toml --initial $(OUT)/cowling-stress/star.h5 --out $(OUT)/cowling-stress/scaled --force perturbation.density_scale=1.2 scene.t_end="$(STRESS_T)"
	sphincs-analyze run $(OUT)/cowling-stress/scaled --json > $(OUT)/cowling-stress/scaled.json
	python scripts/cowling_stress_summary.py $(OUT)/cowling-stress

# Stability stress scenes: none may produce NaN, negative density or pressure, or an
# uncounted con2prim failure (sphincs-analyze reports the run's minima and counters). The
# rarefied scenes get a wider cross-section: their smoothing lengths grow as the gas thins.
STRESS_NX ?= 40
stress:
	@mkdir -p $(OUT)/stress
	sphincs-id shocktube --left rho=1,p=1000,v=0 --right rho=1,p=0.01,v=0 --nx $(STRESS_NX) -o $(OUT)/stress/mm2.h5
	sphincs-evolve scenes/shocktube.toml --initial $(OUT)/stress/mm2.h5 --out $(OUT)/stress/mm2 --force scene.t_end=0.2
	sphincs-analyze shocktube $(OUT)/stress/mm2 --json --plot $(OUT)/stress/mm2.png > $(OUT)/stress/mm2.json
	sphincs-id shocktube --left rho=1,p=1e5,v=0 --right rho=1,p=0.01,v=0 --nx $(STRESS_NX) -o $(OUT)/stress/blast.h5
	sphincs-evolve scenes/shocktube.toml --initial $(OUT)/stress/blast.h5 --out $(OUT)/stress/blast --force scene.t_end=0.02 output.snapshot_every=0.01 output.checkpoint_every=0.01
	sphincs-id shocktube --left rho=1,p=1,v=0.9 --right rho=1,p=1,v=-0.9 --nx $(STRESS_NX) --cells-yz 8 -o $(OUT)/stress/collide.h5
	sphincs-evolve scenes/shocktube.toml --initial $(OUT)/stress/collide.h5 --out $(OUT)/stress/collide --force scene.t_end=0.2
	sphincs-analyze shocktube $(OUT)/stress/collide --json --plot $(OUT)/stress/collide.png > $(OUT)/stress/collide.json
	sphincs-id shocktube --left rho=1,p=1,v=0 --right vacuum --nx $(STRESS_NX) --cells-yz 8 -o $(OUT)/stress/vacuum.h5
	sphincs-evolve scenes/shocktube.toml --initial $(OUT)/stress/vacuum.h5 --out $(OUT)/stress/vacuum --force scene.t_end=0.1
	python scripts/stress_summary.py $(OUT)/stress

# BSSN "apples with apples" tests (Alcubierre et al. 2004) and a puncture. Each ends with one
# JSON object. Waves: points on x in [-0.5, 0.5] (AwA's resolution rho is points / 50),
# 10 crossing times.
GAUGE_POINTS ?= 50 100 200
# the linear wave's error (A = 1e-8) meets the round-off floor (~5e-15 per crossing) at 200
LINEAR_POINTS ?= 24 48 96
define bssn_waves
	@mkdir -p $(OUT)/$(1)
	for n in $(3); do \
	  /usr/bin/env time -f %e -o $(OUT)/$(1)/wall_$$n.txt \
	    sphincs-evolve scenes/$(1).toml grid.points_per_level=$$n \
	      --out $(OUT)/$(1)/run_$$n --force || exit 1; \
	done
	sphincs-analyze constraints $(foreach n,$(3),$(OUT)/$(1)/run_$(n)) --json \
	  --plot $(OUT)/$(1)/constraints.png > $(OUT)/$(1)/constraints.json
	python scripts/bssn_summary.py wave results/$(1).json $(OUT)/$(1)/constraints.json $(2) \
	  $(foreach n,$(3),$(OUT)/$(1)/wall_$(n).txt)
endef

# the Hamiltonian constraint converges (the data satisfy the constraints exactly)
bssn-gauge-wave:
	$(call bssn_waves,bssn-gauge-wave,H_L2,$(GAUGE_POINTS))

# the Hamiltonian constraint is O(A^2) = round-off: the error against the exact solution converges
bssn-linear-wave:
	$(call bssn_waves,bssn-linear-wave,solution_error,$(LINEAR_POINTS))

# Noise on Minkowski: the production gauge at rho = 1 (100 crossing times) and rho = 2 (50),
# and without dissipation; AwA's harmonic gauge without dissipation (weakly hyperbolic:
# linear growth).
ROBUST_T ?= 100
ROBUST_T2 ?= 50
bssn-robust:
	@mkdir -p $(OUT)/bssn-robust
	sphincs-evolve scenes/bssn-robust.toml scene.t_end=$(ROBUST_T) --out $(OUT)/bssn-robust/rho1 --force
	sphincs-evolve scenes/bssn-robust.toml scene.t_end=$(ROBUST_T2) grid.points_per_level=100 vacuum.amplitude=2.5e-11 --out $(OUT)/bssn-robust/rho2 --force
	sphincs-evolve scenes/bssn-robust.toml scene.t_end=$(ROBUST_T) bssn.dissipation=0 --out $(OUT)/bssn-robust/rho1_no_dissipation --force
	sphincs-evolve scenes/bssn-robust.toml scene.t_end=$(ROBUST_T) bssn.dissipation=0 bssn.slicing=harmonic bssn.shift=zero --out $(OUT)/bssn-robust/awa_harmonic_no_dissipation --force
	for r in rho1 rho2 rho1_no_dissipation awa_harmonic_no_dissipation; do \
	  sphincs-analyze constraints $(OUT)/bssn-robust/$$r --json --plot $(OUT)/bssn-robust/$$r.png > $(OUT)/bssn-robust/$$r.json || exit 1; \
	done
	python scripts/bssn_summary.py robust results/bssn-robust.json $(foreach r,rho1 rho2 rho1_no_dissipation awa_harmonic_no_dissipation,$(OUT)/bssn-robust/$(r).json)

# The star in its own evolving spacetime (particles and BSSN coupled both ways, METHOD.md 4):
# DYN_T of star time at each of DYN_RES (particles:points per level, the particle spacing and
# dx shrinking together), F and H1 against the full-GR radial modes, the central density's
# drift, conservation, the constraints and their convergence between the resolutions, and the
# error against wall time; then the unstable star of the migration test (rho_c = 7.993e-3)
# without perturbation, which must stop cleanly or settle.
DYN_RES ?= 2000:16 4000:24
DYN_T ?= 10 ms
DYN_TMIN ?= 0.3 ms
DYN_N = $(foreach r,$(DYN_RES),$(firstword $(subst :, ,$(r))))
# DYN_NAME names the output folder and results/<name>.json; DYN_EXTRA adds scene overrides;
# DYN_RESTART=1 continues the runs from their checkpoints (a run longer than a session).
DYN_NAME ?= tov-dynamic
DYN_EXTRA ?=
DYN_DIR = $(OUT)/$(DYN_NAME)
tov-dynamic:
	@mkdir -p $(DYN_DIR)
	for r in $(DYN_RES); do n=$${r%:*}; p=$${r#*:}; \
	  { [ -n "$(DYN_RESTART)" ] || { rm -f $(DYN_DIR)/wall_$$n.txt; \
	    sphincs-id tov $(STAR) --particles $$n --neighbours 100 -o $(DYN_DIR)/star_$$n.h5; }; } && \
	  /usr/bin/env time -a -f %e -o $(DYN_DIR)/wall_$$n.txt \
	    sphincs-evolve scenes/tov-dynamic.toml \
	      $(if $(DYN_RESTART),--restart,--initial $(DYN_DIR)/star_$$n.h5 --force) \
	      --out $(DYN_DIR)/run_$$n scene.t_end="$(DYN_T)" grid.points_per_level=$$p $(DYN_EXTRA) && \
	  sphincs-analyze modes $(DYN_DIR)/run_$$n --json --t-min "$(DYN_TMIN)" \
	    --plot $(DYN_DIR)/spectrum_$$n.png > $(DYN_DIR)/modes_$$n.json && \
	  sphincs-analyze run $(DYN_DIR)/run_$$n --json > $(DYN_DIR)/health_$$n.json || exit 1; \
	done
	sphincs-analyze constraints $(foreach n,$(DYN_N),$(DYN_DIR)/run_$(n)) --json \
	  --plot $(DYN_DIR)/constraints.png > $(DYN_DIR)/constraints.json
	python scripts/modes_summary.py results/$(DYN_NAME).json \
	  "K = 100, Gamma = 2, rho_c = 1.28e-3 TOV star, particles and BSSN metric coupled$(if $(DYN_EXTRA),; $(DYN_EXTRA))" \
	  --constraints $(DYN_DIR)/constraints.json \
	  $(foreach n,$(DYN_N),$(n):$(DYN_DIR)/modes_$(n).json:$(DYN_DIR)/wall_$(n).txt:$(DYN_DIR)/health_$(n).json)
	python bench/update_readme.py ../README.md results

# The same star with subcycling (issue 17): 3 octant levels of 48 points, outer boundary 80 M,
# so that level 0 (dx 3.3 M) holds no matter within 8 of its points of level 1's edge and
# steps on its own; the finest dx (0.83 M) is that of the 4000:24 run above.
tov-dynamic-subcycled:
	$(MAKE) tov-dynamic DYN_NAME=tov-dynamic-subcycled DYN_RES=4000:48 \
	  DYN_EXTRA="grid.levels=3 grid.outer_boundary=80.0 bssn.subcycling=true"

# The first transient against the APM's start (issue 21): the tov-dynamic star at 4000
# particles over APT_T, its particles from the stretched lattice kept as it is (one APM
# iteration: what the code kept before the APM converged), from the stretched lattice relaxed
# by the APM (the default) and from a jittered uniform lattice relaxed by it; the central
# density's swing over the first 0.5 ms of each, into results/apm-transient.json.
APT_T ?= 0.5 ms
APT_DIR = $(OUT)/apm-transient
APT_RUNS := unrelaxed:--apm-iterations=1 stretched:--apm-start=stretched random:--apm-start=random
apm-transient:
	@mkdir -p $(APT_DIR)
	for r in $(APT_RUNS); do l=$${r%%:*}; a=$${r#*:}; \
	  sphincs-id tov $(STAR) --particles 4000 --neighbours 100 $$a -o $(APT_DIR)/star_$$l.h5 && \
	  rm -f $(APT_DIR)/wall_$$l.txt && /usr/bin/env time -f %e -o $(APT_DIR)/wall_$$l.txt \
	    sphincs-evolve scenes/tov-dynamic.toml --initial $(APT_DIR)/star_$$l.h5 --force \
	      --out $(APT_DIR)/run_$$l scene.t_end="$(APT_T)" || exit 1; \
	done
	python scripts/apm_transient.py results/apm-transient.json \
	  $(foreach r,$(APT_RUNS),$(firstword $(subst :, ,$(r))):$(APT_DIR)/star_$(firstword $(subst :, ,$(r))).h5:$(APT_DIR)/run_$(firstword $(subst :, ,$(r))):$(APT_DIR)/wall_$(firstword $(subst :, ,$(r))).txt)

# A binary neutron-star merger (issue 19): the LORENE reference binary (45 km, 17x13x12, the rule
# of bns-lorene-reference), then for each resolution of BNS_RES (particles:points per level) the
# APM particles at the scene's 100 neighbours (sphincs-evolve refuses others) with the grid file on the scene's mesh and scenes/bns-merger.toml
# evolved to BNS_T in restartable pieces in out/bns-merger/PARTICLES_POINTS: a run that has a
# checkpoint continues from it, and wall.txt collects the wall time of each piece; then each
# run's merger analysis (merger.json, merger.png), its ejecta (ejecta.json, ejecta.png: v_inf and
# polar-angle histograms, origin), density slices (density_xy_snap_NNNNNN.png,
# density_xz_...) and the summary of all (results/bns-merger.json). The default 20000:64 is the
# mesh bench-bns times; 10000:48 is the coarse one (about 0.3 h per ms). BNS_EXTRA adds scene
# overrides, BNS_ANALYZE options of sphincs-analyze merger (e.g. --radius 100 while the wave has
# not yet reached 200 M). The remnant's collapse needs finer levels than the inspiral (a horizon
# of coordinate radius ~1 M against a finest dx of 1.08 or 0.81 M), and levels are not yet added
# while levels subcycle: continue the last pieces before the merger with
# BNS_EXTRA='$(BNS_COLLAPSE)' (a restart may raise grid.max_levels and switch subcycling off;
# each added level halves the step).
BNS_RES ?= 20000:64
BNS_T ?= 12 ms
BNS_EXTRA ?=
BNS_COLLAPSE = grid.max_levels=8 collapse.add_level_below=[0.4,0.25] bssn.subcycling=false
BNS_ANALYZE ?=
# the density in the orbital and the x-z plane at these times (the nearest snapshots)
BNS_RENDER_T ?= 0,0.25 ms,0.5 ms,1 ms,2 ms,4 ms,6 ms,8 ms,10 ms,12 ms
# BNS_SEP (km) picks the LORENE binary, each in its own out/bns-merger-42km/ and
# results/bns-merger-42km.json (45 km, the default, keeps out/bns-merger/). 42 km is the closest
# LORENE's Bin_star converges to at 17x13x12 (40, 38, 35 km fail near mass shedding, with one
# sentence from sphincs-id); its binary widened to the 45 km one's orbit (README), so it does
# not yet merge sooner.
BNS_SEP ?= 45
BNS_TAG = bns-merger$(if $(filter-out 45,$(BNS_SEP)),-$(BNS_SEP)km)
BNS_DIR = $(OUT)/$(BNS_TAG)
BNS_LORENE = $(OUT)/bns-ref/$(BNS_SEP)_17.lorene/resu.d
bns-merger: $(OUT)/bns-ref/$(BNS_SEP)_17.json
	for r in $(BNS_RES); do n=$${r%:*}; p=$${r#*:}; d=$(BNS_DIR)/$${n}_$$p; mkdir -p $$d; \
	  { [ -f $$d/bns.h5 ] || sphincs-id bns --lorene $(BNS_LORENE) --particles $$n \
	      --neighbours 100 --equatorial-symmetry --levels 6 --points $$p --outer 832 \
	      --symmetry bitant --json -o $$d/bns.h5 > $$d/id.json; } && \
	  /usr/bin/env time -a -f %e -o $$d/wall.txt sphincs-evolve scenes/bns-merger.toml \
	    $$( [ -f $$d/run/checkpoint.h5 ] && echo --restart || echo --initial $$d/bns.h5 ) \
	    --out $$d/run scene.t_end="$(BNS_T)" grid.points_per_level=$$p $(BNS_EXTRA) && \
	  sphincs-analyze merger $$d/run --json $(BNS_ANALYZE) --plot $$d/merger.png > $$d/merger.json && \
	  sphincs-analyze ejecta $$d/run --json --plot $$d/ejecta.png > $$d/ejecta.json && \
	  for pl in xy xz; do sphincs-analyze render $$d/run --quantity density --plane $$pl --log \
	    --half-width 40 --times "$(BNS_RENDER_T)" --out $$d/density_$$pl.png || exit 1; done \
	    || exit 1; \
	done
	python scripts/merger_summary.py results/$(BNS_TAG).json \
	  $(foreach r,$(BNS_RES),$(r):$(BNS_DIR)/$(subst :,_,$(r))/merger.json:$(BNS_DIR)/$(subst :,_,$(r))/wall.txt)

# Collapse of the unstable star (issue 18): scenes/tov-collapse.toml at two resolutions
# (particles:points per level), each run to its end (every particle swallowed, or
# COLLAPSE_T), its collapse report and figure; results/tov-collapse.json and the README table.
# COLLAPSE_RESTART=1 continues every run from its checkpoint (wall times add up per piece).
UNSTABLE := --eos polytrope --K 100 --gamma 2 --rho-c 7.993e-3
COLLAPSE_RES ?= 2000:24 4000:24
COLLAPSE_T ?= 0.5 ms
COLLAPSE_N = $(foreach r,$(COLLAPSE_RES),$(firstword $(subst :, ,$(r))))
COLLAPSE_DIR = $(OUT)/tov-collapse
tov-collapse:
	@mkdir -p $(COLLAPSE_DIR)
	for r in $(COLLAPSE_RES); do n=$${r%:*}; p=$${r#*:}; \
	  { [ -n "$(COLLAPSE_RESTART)" ] || { rm -f $(COLLAPSE_DIR)/wall_$$n.txt; \
	    sphincs-id tov $(UNSTABLE) --particles $$n --neighbours 100 -o $(COLLAPSE_DIR)/star_$$n.h5; }; } && \
	  /usr/bin/env time -a -f %e -o $(COLLAPSE_DIR)/wall_$$n.txt \
	    sphincs-evolve scenes/tov-collapse.toml \
	      $(if $(COLLAPSE_RESTART),--restart,--initial $(COLLAPSE_DIR)/star_$$n.h5 --force) \
	      --out $(COLLAPSE_DIR)/run_$$n scene.t_end="$(COLLAPSE_T)" grid.points_per_level=$$p && \
	  sphincs-analyze collapse $(COLLAPSE_DIR)/run_$$n --json \
	    --plot $(COLLAPSE_DIR)/collapse_$$n.png > $(COLLAPSE_DIR)/collapse_$$n.json || exit 1; \
	done
	python scripts/collapse_summary.py results/tov-collapse.json \
	  $(foreach n,$(COLLAPSE_N),$(n):$(COLLAPSE_DIR)/collapse_$(n).json:$(COLLAPSE_DIR)/wall_$(n).txt)
	python bench/update_readme.py ../README.md results

# Migration of the same star, unperturbed, onto the stable branch (issue 18): at least 3 ms,
# particles that leave the mesh move on in the monopole; results/tov-migration.json and a
# figure of the particles' slices. MIGRATION_RESTART=1 continues from the checkpoint.
MIGRATION_N ?= 2000
MIGRATION_T ?= 3 ms
MIGRATION_DIR = $(OUT)/tov-migration
tov-migration:
	@mkdir -p $(MIGRATION_DIR)
	{ [ -n "$(MIGRATION_RESTART)" ] || { rm -f $(MIGRATION_DIR)/wall.txt; \
	  sphincs-id tov $(UNSTABLE) --particles $(MIGRATION_N) --neighbours 100 -o $(MIGRATION_DIR)/star.h5; }; }
	/usr/bin/env time -a -f %e -o $(MIGRATION_DIR)/wall.txt \
	  sphincs-evolve scenes/tov-migration.toml \
	    $(if $(MIGRATION_RESTART),--restart,--initial $(MIGRATION_DIR)/star.h5 --force) \
	    --out $(MIGRATION_DIR)/run scene.t_end="$(MIGRATION_T)"
	sphincs-analyze collapse $(MIGRATION_DIR)/run --json --plot $(MIGRATION_DIR)/slices.png \
	  > $(MIGRATION_DIR)/report.json
	python scripts/migration_summary.py results/tov-migration.json $(MIGRATION_DIR)/run $(MIGRATION_DIR)/wall.txt
	python bench/update_readme.py ../README.md results

UNSTABLE_T ?= 1 ms
tov-unstable:
	@mkdir -p $(OUT)/tov-unstable
	sphincs-id tov --eos polytrope --K 100 --gamma 2 --rho-c 7.993e-3 --particles 4000 --neighbours 100 -o $(OUT)/tov-unstable/star.h5
	-sphincs-evolve scenes/tov-dynamic.toml --initial $(OUT)/tov-unstable/star.h5 --out $(OUT)/tov-unstable/run --force \
	  scene.t_end="$(UNSTABLE_T)" grid.outer_boundary=12.0 output.snapshot_every="0.1 ms" output.checkpoint_every="0.1 ms"
	sphincs-analyze run $(OUT)/tov-unstable/run --json > $(OUT)/tov-unstable/health.json
	sphincs-analyze constraints $(OUT)/tov-unstable/run --json > $(OUT)/tov-unstable/constraints.json

# Gravitational waves on analytic data: the Teukolsky quadrupole wave evolved at three
# resolutions (dx = 0.4, 0.27, 0.2 for a pulse of width 1.5) with psi4 on three spheres, its
# strain, the analytic chirp and the rotating binary; one JSON object of the errors.
GW_POINTS ?= 60 90 120
gw-teukolsky:
	@mkdir -p $(OUT)/gw-teukolsky
	for n in $(GW_POINTS); do \
	  /usr/bin/env time -f %e -o $(OUT)/gw-teukolsky/run_$$n.wall \
	    sphincs-evolve scenes/gw-teukolsky.toml grid.points_per_level=$$n \
	      --out $(OUT)/gw-teukolsky/run_$$n --force || exit 1; \
	done
	python scripts/gw_teukolsky.py results/gw-teukolsky.json $(foreach n,$(GW_POINTS),$(OUT)/gw-teukolsky/run_$(n))

# A Schwarzschild puncture on 6 levels for 200 M: it must settle to the trumpet and stay stable.
PUNCTURE_T ?= 200
# PUNCTURE_RUNS: unsubcycled and/or subcycled (bssn.subcycling); each replaces its own row.
PUNCTURE_RUNS ?= subcycled
bssn-puncture:
	@mkdir -p $(OUT)/bssn-puncture
	for r in $(PUNCTURE_RUNS); do \
	  /usr/bin/env time -f %e -o $(OUT)/bssn-puncture/wall_$$r.txt \
	    sphincs-evolve scenes/bssn-puncture.toml scene.t_end=$(PUNCTURE_T) \
	      bssn.subcycling=$$([ $$r = subcycled ] && echo true || echo false) \
	      --out $(OUT)/bssn-puncture/run_$$r --force && \
	  sphincs-analyze constraints $(OUT)/bssn-puncture/run_$$r --json \
	    --plot $(OUT)/bssn-puncture/constraints_$$r.png > $(OUT)/bssn-puncture/constraints_$$r.json && \
	  python scripts/bssn_summary.py puncture results/bssn-puncture.json \
	    $(OUT)/bssn-puncture/constraints_$$r.json $(OUT)/bssn-puncture/wall_$$r.txt $$r || exit 1; \
	done
	python bench/update_readme.py ../README.md results

bench: bench-tov bench-apm bench-sph bench-cowling bench-bssn bench-coupled bench-bns

# The binary's step (issue 17): 20 coupled steps of two particle stars 45 km apart on 6 bitant
# levels of 64^3 (about 10 min). BASELINE=<commit> re-measures that commit in the same run as
# the first row; BNS_LABEL names this tree's row; BNS_SUBCYCLING=1 adds this tree's row with
# bssn.subcycling = true, measured in the same run (blocks of a whole step of the coarsest
# level, 32 particle steps, alternating with the unsubcycled row's); BNS_REPEATS blocks per row.
BNS_STEPS ?= 20
BNS_REPEATS ?= 1
BNS_LABEL ?= current
bench-bns:
	python bench/bench_bns.py --out results/bench_bns.json --steps $(BNS_STEPS) --repeats $(BNS_REPEATS) --label "$(BNS_LABEL)" \
	  $(if $(BASELINE),--baseline $(BASELINE)) $(if $(BNS_SUBCYCLING),--subcycling)
	python bench/update_readme.py ../README.md results

bench-coupled:
	python bench/bench_coupled.py --out results/bench_coupled.json --n 2000 4000 16000 --points 16 24 40
	python bench/update_readme.py ../README.md results

bench-bssn:
	python bench/bench_bssn.py --out results/bench_bssn.json
	python bench/update_readme.py ../README.md results

bench-cowling:
	python bench/bench_cowling.py --out results/bench_cowling.json --neighbours 100 --n 4000 16000
	python bench/update_readme.py ../README.md results

bench-tov:
	python bench/bench_tov.py --out results/bench_tov.json
	python bench/update_readme.py ../README.md results

# The binary rows place 2 x 2e4, 5e4 and 1e5 particles on the 45 km, 17x13x12 LORENE binary
# of bns-lorene-reference (computed first if missing, about 5 min); without LORENE they are
# skipped.
bench-apm:
	$(if $(LORENE_OK),$(MAKE) $(OUT)/bns-ref/45_17.json)
	python bench/bench_apm.py --out results/bench_apm.json \
	  $(if $(LORENE_OK),--lorene $(OUT)/bns-ref/45_17.lorene/resu.d)
	python bench/update_readme.py ../README.md results

bench-sph:
	python bench/bench_sph.py --out results/bench_sph.json
	NUMBA_NUM_THREADS=1 python bench/bench_sph.py --out results/bench_sph_1thread.json
	python bench/update_readme.py ../README.md results

# LORENE binaries (issue 9): an irrotational Gamma = 2 equal-mass binary (kappa = 0.03325 in
# LORENE's units = K 123.719, M_b = 1.625 per star) at 45 and 50 km, with LORENE at 9x7x4 and
# 17x13x12 collocation points (about 1 + 12 min per separation on one core): Omega, M_ADM, J
# and the virial error, with the LORENE version and the parameter files, into
# results/bns-lorene-reference.json. Needs LORENE (`make lorene` at the top level).
BNS_REF_CASES := 45_9 45_17 50_9 50_17
bns-lorene-reference: $(foreach c,$(BNS_REF_CASES),$(OUT)/bns-ref/$(c).json)
	python scripts/bns_reference.py $(OUT)/bns-ref results/bns-lorene-reference.json

$(OUT)/bns-ref/%.json:
	@mkdir -p $(OUT)/bns-ref
	sphincs-id bns --K 123.71917795810697 --gamma 2 --baryon-mass 1.625 --irrotational \
	  --separation $(word 1,$(subst _, ,$*))km --resolution $(word 2,$(subst _, ,$*)) \
	  --workdir $(OUT)/bns-ref/$*.lorene --points 32 --json -o $(OUT)/bns-ref/$*.nc > $@.tmp
	mv $@.tmp $@
