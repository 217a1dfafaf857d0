# handarm pipeline. The main job (`make results`): mesh -> calibrate -> modal -> images -> harmonic -> glove ->
# biodynamics (impedance, power) -> fidelity (the shipped variants) -> report. The research protocols (`make
# research`): the closed loop on the measured tables and its observed variants, the impedance fit, the OMA check,
# the Table 5 diagnosis and the mesh convergence; their committed outputs are read by the report, and `make
# research` writes them anew, then the main job and the report. Each step calls the CLI; make skips up-to-date
# steps; every step writes its outputs atomically, so an interrupted run leaves no half-written file behind.
# Every FE step asks results/cache/ (not in git, safe to delete) for the modes of a system solved before by any
# step or run (handarm.fem.solutions: keyed by the matrices and the FE code, never stale).
PY      ?= .venv/bin/python
HANDARM ?= .venv/bin/handarm
SUBJECT ?= mean
MESH_SIZE ?= 0.006
# Every package source file: what `.deps.mk` is derived from.
SRC := $(wildcard core/*.py handarm/*.py handarm/steps/*.py geometry/*.py fem/*.py analysis/*.py analysis/*/*.py lab/*.py)
M := results/mesh/arm.msh

# Each step's prerequisites are derived, never hand-kept: `handarm deps` writes STEP_<command> (every source file
# the command's step module imports, transitively) into .deps.mk, remade whenever a source file changes
# (tests/test_architecture.py fails when a rule that runs a command does not list its STEP_ variable).
-include .deps.mk
.deps.mk: .venv/.installed $(SRC)
	$(HANDARM) deps --out $@

.PHONY: all results research install test lint bench studies mesh convergence fidelity biodynamics impedance-fit calibrate modal images harmonic glove lab oma-check diagnosis diagnosis-table5 report clean

all: results
results: report
RESEARCH := results/fidelity/loop.json results/fidelity/observed.json results/fidelity/impedance.json \
	results/oma/verification/summary.json results/diagnosis/table5/report.md results/verification/mesh_convergence.json
research: $(RESEARCH) $(STEP_report)
	$(MAKE) results
	$(HANDARM) report --results results

install: .venv/.installed
.venv/.installed: pyproject.toml
	python3 -m venv .venv
	.venv/bin/pip install --quiet --upgrade pip
	.venv/bin/pip install --quiet -e '.[test]'
	touch $@

mesh: $(M)
$(M): .venv/.installed $(STEP_mesh) core/data/table1_anthropometry_six_subjects.csv
	$(HANDARM) mesh --subject $(SUBJECT) --mesh-size $(MESH_SIZE) --out $@

# Calibration comes first: the modal, harmonic, OMA-check and lab steps use its parameter set (the Table 5
# diagnosis starts from the uncalibrated Table 2 set, as the paper did; the blind study's lab uses it too).
P := results/calibration/parameters.toml
calibrate: $(P)
$(P): $(M) $(STEP_calibrate)
	$(HANDARM) calibrate --mesh $(M) --out results/calibration

# Mesh convergence of the first ten frequencies (the README's claim; ~2 min).
convergence: results/verification/mesh_convergence.json
results/verification/mesh_convergence.json: $(P) $(STEP_convergence)
	$(HANDARM) convergence --params $(P) --out results/verification

modal: results/modal/table3_comparison.md
results/modal/table3_comparison.md: $(M) $(P) $(STEP_modal)
	$(HANDARM) modal --mesh $(M) --params $(P) --out results/modal

images: results/modal/shoulder_motion/mode_08.png
results/modal/shoulder_motion/mode_08.png: results/modal/table3_comparison.md $(STEP_images)
	$(HANDARM) images --modal results/modal --n-images 8

harmonic: results/harmonic/table5_comparison.md
results/harmonic/table5_comparison.md: $(M) $(P) $(STEP_harmonic)
	$(HANDARM) harmonic --mesh $(M) --params $(P) --out results/harmonic

glove: results/glove/assessment.md
results/glove/assessment.md: .venv/.installed $(STEP_glove)
	$(HANDARM) glove model --out results/glove
	$(HANDARM) glove fit --out results/glove
	$(HANDARM) glove assess --out results/glove

# Measurement side: six virtual subjects x three repetitions on the calibrated model, then H1
# transmissibility and OMA-ARMA on the files. Not part of `results` (about 10 min on 2 cores); LAB_ORDER is
# the AR order of the make target (the CLI default is the paper's 220; why 60 here: "Choice of p_max" in
# analysis/measurement/oma.py).
LAB := results/virtual_lab/default
LAB_ORDER ?= 60
lab: results/oma/default/modes.csv

# OMA-ARMA scored against the FE modes that made the data (~0.5 min, part of `research`).
oma-check: results/oma/verification/summary.json
results/oma/verification/summary.json: $(P) $(STEP_oma_check)
	$(HANDARM) oma-check --params $(P) --out results/oma/verification
$(LAB)/truth.json: $(P) $(STEP_simulate)
	$(HANDARM) simulate --out $(LAB) --params $(P)
results/transmissibility/default/resonances_summary.csv: $(LAB)/truth.json $(STEP_transmissibility)
	$(HANDARM) transmissibility $(LAB)/measurements --out results/transmissibility/default
results/oma/default/modes.csv: $(LAB)/truth.json results/transmissibility/default/resonances_summary.csv $(STEP_oma)
	$(HANDARM) oma $(LAB)/measurements --order $(LAB_ORDER) --out results/oma/default

# Fidelity: every variant and the paper's FE columns scored against Tables 4 and 5, with chance levels.
fidelity: results/fidelity/score.json results/fidelity/loop.json results/fidelity/observed.json
# The built-in variants and the shipped variant files (written by the loop, `make research`), on the pipeline mesh.
VARIANTS := $(wildcard results/fidelity/variants/*.toml)
results/fidelity/score.json: $(M) $(P) $(VARIANTS) $(STEP_fidelity)
	$(HANDARM) fidelity --mesh $(M) --params $(P) --variants results/fidelity/variants --out results/fidelity
# The closed loop on the measured tables, scored out of sample (~4 min; 12 mm mesh, reduced arm, full-FE check, the
# out-of-plane test).
results/fidelity/loop.json: $(P) $(STEP_fidelity_loop)
	$(HANDARM) fidelity-loop --params $(P) --out results/fidelity
# The loop's variants observed as the subjects were: OMA-ARMA on five virtual-lab records each (~2 min).
results/fidelity/observed.json: results/fidelity/loop.json $(STEP_fidelity_observed)
	$(HANDARM) fidelity-observed --variants results/fidelity/variants --out results/fidelity

# Diagnosis: the paper's Table 5 from the fixed-shoulder model (part of `research`), and the blind
# study on virtual-lab sets with random undeclared effects (`make diagnosis`, not in results: about 40 min on
# 2 cores for 48 FE + 32 glove cases; an interrupted run resumes). Seed 8: the verdict thresholds were set on
# seed 7's cases, so the study scores them on draws they were not set on.
diagnosis-table5: results/diagnosis/table5/report.md
results/diagnosis/table5/report.md: $(M) $(STEP_diagnose_table5)
	$(HANDARM) diagnose-table5 --mesh $(M) --out results/diagnosis/table5
diagnosis: results/diagnosis/study.md
results/diagnosis/study.md: .venv/.installed $(STEP_diagnose_study)
	$(HANDARM) diagnose-study --out results/diagnosis --workers 2 --seed 8

# Biodynamics: driving-point impedance, apparent mass, absorbed power, derived weightings (~2-3 min): the FE arm in
# both conditions at elbow 90 deg (the ISO 10068 posture, scored against GOST 12.4.094 Table 23) and 180 deg (the
# pipeline's mesh), and the glove-hand-arm model bare and with the Air1 glove.
BIO_MODELS := fe_shoulder_motion_elbow90 fe_fixed_shoulder_elbow90 fe_shoulder_motion_elbow180 fe_fixed_shoulder_elbow180 fe_biodynamic_elbow90 glove_bare glove_air1
GOST := core/data/gost_12_4_094_table23_impedance_yh.csv
biodynamics: $(foreach m,$(BIO_MODELS),results/biodynamics/$(m)/power.json)
results/biodynamics/%/impedance.json: $(M) $(P) $(STEP_impedance) $(GOST)
	$(HANDARM) impedance --model $* $(if $(findstring glove,$*),,$(if $(findstring biodynamic,$*),--params $(BIO),--mesh $(M) --params $(P) --mesh-size $(MESH_SIZE)) --reference $(GOST)) --out results/biodynamics
# The FE arm through the hand-handle interface, fitted on ISO 10068 and Table 4 and scored on the other (~6 min alone on 2 cores on a warm solution store, ~10 min cold):
# results/fidelity/impedance.md, the shipped set biodynamic.toml (its impedance and power: fe_biodynamic_elbow90).
BIO := results/fidelity/biodynamic.toml
impedance-fit: results/fidelity/impedance.json
results/fidelity/impedance.json: $(P) $(STEP_impedance_fit)
	$(HANDARM) impedance-fit --params $(P) --results results
results/biodynamics/fe_biodynamic_elbow90/impedance.json: $(BIO)
.PRECIOUS: results/biodynamics/%/impedance.json
results/biodynamics/%/power.json: results/biodynamics/%/impedance.json $(STEP_power)
	$(HANDARM) power --model $* --out results/biodynamics

# Studies on dask.distributed (not part of `results`; about 3 min on 2 cores): the Table 2 material sensitivity of
# each condition (1024-run Saltelli designs on the reduced arm), the Table 1 population (re-meshed per subject,
# resonances at the sensors scored against Table 4) and the Air1 glove over hands (glove-hand-arm model).
STUDIES := $(wildcard studies/*.toml)
studies: $(foreach s,$(STUDIES),results/studies/$(basename $(notdir $(s)))/report.md)
results/studies/%/report.md: studies/%.toml .venv/.installed $(STEP_study)
	$(HANDARM) study $< --out results/studies

report: results/REPORT.md
# The report of the main job's outputs; it reads the research outputs as committed (`make research` remakes them).
results/REPORT.md: $(foreach m,$(BIO_MODELS),results/biodynamics/$(m)/power.json) results/modal/shoulder_motion/mode_08.png results/harmonic/table5_comparison.md results/glove/assessment.md results/fidelity/score.json $(STEP_report)
	$(HANDARM) report --results results

test: .venv/.installed
	.venv/bin/ruff check .
	PYVISTA_OFF_SCREEN=true .venv/bin/python -m pytest -q -n 2 --dist loadfile

lint: .venv/.installed
	.venv/bin/ruff check .

bench: .venv/.installed $(M)
	$(PY) -m benchmarks.run

clean:
	rm -rf results/mesh results/verification results/fidelity results/transmissibility/model results/calibration results/modal results/harmonic results/glove results/diagnosis/table5 results/oma/verification results/biodynamics results/REPORT.md
