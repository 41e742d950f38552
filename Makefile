# silo: every command a reader needs. `make reproduce` is the main job, `make test`
# runs every test. Nothing to install by hand: cargo fetches the crates.

CARGO ?= cargo
TARGET := $(or $(CARGO_TARGET_DIR),target)
SILO  := $(TARGET)/release/silo
TIER  ?= quick

EXPERIMENTS := fig3_discharge fig4_5_rates fig6_8_profiles
## The full tier also checks its model where it extrapolates (experiments/model_check.ron).
EXPERIMENTS_full := model_check $(EXPERIMENTS)
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)

.PHONY: all build test test-slurm lint bench bench-peer bench-discharge scaling fixture reproduce runs analyse verify speed-accuracy scale dk-curve clogging drain clean

all: build

build:
	$(CARGO) build --release --locked

## Every test: unit, integration, doc tests and snapshots.
test:
	$(CARGO) test --profile tests --locked

## A real one-node Slurm (installed from Debian if missing) runs a smoke campaign as a
## job array; its merged SHA256SUMS must equal a local run's. It runs make test's build
## of silo (built here if missing: the bits are the same as release's).
test-slurm:
	$(CARGO) test --profile tests --locked --no-run --test manifests
	SILO=$(abspath $(TARGET))/tests/silo tests/slurm/run.sh

## Formatting and clippy, as CI runs them. Clippy checks make test's build (the release
## profile without LTO), so the build scripts and procedural macros it compiles (zstd's
## C library above all) serve make test too.
lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --profile tests --locked --all-targets -- -D warnings

## Criterion benchmarks on the seeded 5000-grain fixture.
bench:
	$(CARGO) bench --locked --bench silo_5k

## LIGGGHTS 3.8 and LAMMPS (installed from Debian if missing) against silo on the
## flowing scene, 1 and 2 cores (about 7 minutes).
bench-peer: build
	benches/peer/run.sh

## One full-scale realisation (6000 grains, D = 5.5 d, α = 0) on one thread: wall time,
## grain-steps and each phase's share, beside LIGGGHTS's estimated time (about 30 minutes).
bench-discharge: build
	benches/discharge/run.sh

## Time and peak memory per grain against grain count, 1000 to 100000 grains (about a
## minute; each size in its own process).
scaling: build
	$(SILO) scaling --steps 2000

## Regenerate the benchmarks' fixture (about 6 minutes).
fixture: build
	$(SILO) fixture --out benches/fixtures/silo_5k.bin
	$(SILO) fixture --flowing-from benches/fixtures/silo_5k.bin --out benches/fixtures/silo_5k_flowing.bin

## The engine's first whole-scene run: pour, settle, open, drain.
drain: build
	$(SILO) drain --grains 300 --outlet 5.5 --angle 0
	$(SILO) drain --grains 300 --outlet 5.5 --angle 45
	$(SILO) drain --grains 300 --outlet 5.5 --angle 45 --container hopper

## The paper's results at tier $(TIER) (default quick): every manifest, then the
## analysis, figures and REPORT.md, into results/$(TIER)/. Resumable: rerun to finish.
reproduce: runs analyse verify

runs: build
	@for e in $(or $(EXPERIMENTS_$(TIER)),$(EXPERIMENTS)); do \
	  $(SILO) run experiments/$$e.ron --tier $(TIER) --out results/$(TIER)/runs --jobs $(JOBS) || exit 1; \
	done

## Speed against accuracy (issue #6): a 0.05 T_R reference and one run per knob, then the
## analysis with its chart. Quick tier: about 50 minutes on a 2-core machine (resumable).
## One variant (Y = 1e6 Pa) fails by design: the overlap guard stops every pour, `silo
## run` then exits non-zero, and the analysis reports it; hence the leading '-'.
speed-accuracy: build
	-$(SILO) run experiments/speed_accuracy.ron --tier $(TIER) --out results/$(TIER)/runs --jobs $(JOBS)
	$(SILO) analyse results/$(TIER)
	$(SILO) verify results/$(TIER)

## The paper's scene against the reduced ones (issue #16): about 11 core-hours, resumable;
## committed as realisations land (results/scale verifies while unfinished, against the
## runs' ledgers). `make scale JOBS=1` leaves a core free.
scale: build
	nice $(SILO) run experiments/scale.ron --tier paper --out results/scale/runs --jobs $(JOBS)
	$(SILO) analyse results/scale
	$(SILO) verify results/scale

## Beyond the paper (issue #42): δk(α) to 85° at μ = 0.2, 0.5, 0.8, at the quick scene
## (768 realisations, about 3.7 core-hours; resumable), into results/dk_curve/.
dk-curve: build
	nice $(SILO) run experiments/dk_curve.ron --tier quick --out results/dk_curve/runs --jobs $(JOBS)
	$(SILO) analyse results/dk_curve
	$(SILO) verify results/dk_curve

## Beyond the paper (issue #41): clogging by avalanche statistics, its `paper` tier (the
## reduced scene of experiments/clogging.ron, about 7.9 core-hours; resumable), into
## results/clogging/, then its analysis (#41 steps 4-5: ⟨s⟩ per point, the tail tests,
## the two forms of ⟨s⟩(D), which opening governs clogging, and the clogs per grain
## against results/quick's jams; src/analysis/clogging/). Then the tier paper-exits
## (about 0.7 core-hours): each system's first replica again, its first 10 s, looking at
## the grains as they cross the lip, for the opening projected along their velocity.
clogging: build
	nice $(SILO) run experiments/clogging.ron --tier paper --out results/clogging/runs --jobs $(JOBS)
	nice $(SILO) run experiments/clogging.ron --tier paper-exits --out results/clogging/runs --jobs $(JOBS)
	$(SILO) analyse results/clogging
	$(SILO) verify results/clogging

analyse: build
	$(SILO) analyse results/$(TIER)

## --strict: a file that no SHA256SUMS lists fails too (the committed tiers pass it).
verify: build
	$(SILO) verify --strict results/$(TIER)

clean:
	$(CARGO) clean
