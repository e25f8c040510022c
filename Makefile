# musclerun: every target creates the virtual environment (.venv) when it is missing.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
MR := $(VENV)/bin/musclerun
STAMP := $(VENV)/.installed-stamp

.PHONY: venv test test-fast lint wheel-smoke format reproduce-figure figure-arm figure-quadruped figures results searches robustness mutation bench study-single-joint study-hexapod clean

# the C extensions are rebuilt after an edit to their source (an older build is refused)
$(STAMP): pyproject.toml setup.py musclerun/_steploop.c musclerun/_tfencode.c musclerun/neuron_parameters.py musclerun/extensions.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

## test: the whole suite (slow figure-scale runs included)
test: $(STAMP)
	$(PY) -m pytest -q

## test-fast: the suite without the runs marked slow
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

lint: $(STAMP)
	$(VENV)/bin/ruff check musclerun tests models benchmarks studies
	$(VENV)/bin/ruff format --check musclerun tests models benchmarks studies
	$(VENV)/bin/mypy musclerun

## wheel-smoke: a wheel built without a C compiler, installed into a fresh virtual environment,
## runs examples, simulate, analyze, sweep and optimize outside the repository (as CI does)
wheel-smoke: $(STAMP)
	PYTHON=$(abspath $(PY)) .ci/wheel-smoke

format: $(STAMP)
	$(VENV)/bin/ruff format musclerun tests models benchmarks studies
	$(VENV)/bin/ruff check --fix musclerun tests models benchmarks studies

## reproduce-figure: the paper's Fig. 2 from experiments/hexapod_tripod.yaml into figures/
reproduce-figure: $(STAMP)
	$(MR) simulate experiments/hexapod_tripod.yaml -o out/hexapod_tripod.mcap
	$(MR) analyze out/hexapod_tripod.mcap -o figures
	$(MR) render out/hexapod_tripod.mcap -o figures/hexapod_tripod.mp4 --from 24 --to 30 --gif --if-available

## study-single-joint: regime map of the single joint over (w_s, w_y) with the Hopf line
study-single-joint: $(STAMP)
	$(MR) sweep experiments/study_single_joint_regime.yaml -o out/study_single_joint_regime
	$(MR) plot-sweep out/study_single_joint_regime --x neuron.w_s --y neuron.w_y \
		--metric joint_amplitude_deg.hinge -o figures/regime_single_joint

## study-hexapod: R_tri of the hexapod over the two inter-leg coupling weights
study-hexapod: $(STAMP)
	$(MR) sweep experiments/study_hexapod_coupling.yaml -o out/study_hexapod_coupling
	$(MR) plot-sweep out/study_hexapod_coupling --x coupling.groups.ipsilateral.beta \
		--y coupling.groups.contralateral.beta --metric r_tri -o figures/regime_hexapod

## figure-arm: the legless body (experiments/arm.yaml): joint angles, activities, portraits
figure-arm: $(STAMP)
	$(MR) simulate experiments/arm.yaml -o out/arm.mcap -q
	$(MR) analyze out/arm.mcap -o figures/arm

## figure-quadruped: the quadruped's trot (experiments/quadruped_trot.yaml, seed 0): legs, footfalls, phases
figure-quadruped: $(STAMP)
	$(MR) simulate experiments/quadruped_trot.yaml -o out/quadruped_trot.mcap -q
	$(MR) analyze out/quadruped_trot.mcap -o figures/quadruped

## figures: every committed figure from fresh runs (the paper's figure, video, regime maps)
figures: reproduce-figure figure-arm figure-quadruped study-single-joint study-hexapod

## results: the README's results tables and headline numbers from fresh runs
results: $(STAMP)
	$(PY) studies/results.py --readme README.md --json figures/results.json

## searches: the worked examples of musclerun optimize (README 'Searching for parameters')
searches: $(STAMP)
	$(PY) studies/searches.py

## robustness: the robustness ladders (experiments/study_robustness_*.yaml, 20 seeds each): one
## 'musclerun sweep' per ladder, its figures by 'musclerun plot-sweep' (speed and survival
## against the level), the README table from the folders (studies/robustness.py); exit 1 of a
## sweep (some run failed: counted in the table) does not stop it
RB_METRICS := --metric forward_speed_body_lengths_per_s --metric survived
RB_PUSH := environment.pushes.0.impulse_N_s
robustness: $(STAMP)
	for ladder in rough slope push payload leg_loss friction; do \
		$(MR) sweep experiments/study_robustness_$$ladder.yaml -o out/robustness/$$ladder -q \
			|| [ $$? -eq 1 ] || exit 1; \
	done
	$(MR) plot-sweep out/robustness/rough --x environment.terrain.amplitude_m $(RB_METRICS) \
		-o figures/robustness/rough
	$(MR) plot-sweep out/robustness/slope --x environment.terrain.slope_deg $(RB_METRICS) \
		-o figures/robustness/slope
	$(MR) plot-sweep out/robustness/push --x '$(RB_PUSH)[0]' --at '$(RB_PUSH)[1]=0' \
		$(RB_METRICS) --metric pushes.0.recovery_time_s -o figures/robustness/push_fore_aft
	$(MR) plot-sweep out/robustness/push --x '$(RB_PUSH)[1]' --at '$(RB_PUSH)[0]=0' \
		$(RB_METRICS) --metric pushes.0.recovery_time_s -o figures/robustness/push_lateral
	$(MR) plot-sweep out/robustness/payload --x environment.payload_kg $(RB_METRICS) \
		-o figures/robustness/payload
	$(MR) plot-sweep out/robustness/leg_loss --x environment.damage.0.leg $(RB_METRICS) \
		-o figures/robustness/leg_loss
	$(MR) plot-sweep out/robustness/friction --x environment.friction $(RB_METRICS) \
		-o figures/robustness/friction
	$(PY) studies/robustness.py

## mutation: break the science core on purpose (studies/mutation.py) and list what no test catches
mutation: $(STAMP)
	$(PY) studies/mutation.py --json out/mutation.json

## bench: the speed targets, before (7e477d0) and after side by side (about 3-5 min), into
## figures/bench.json and the README's Speed table: one run vs replay, per-period profile,
## sweeps (pool, Dask), start-up, compression, float32
bench: $(STAMP)
	$(PY) benchmarks/bench.py --json out/bench.json --readme

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache
