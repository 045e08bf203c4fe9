#!/usr/bin/env bash
# The paper's six students from one teacher, one after another, each for the same wall time, then both
# comparison tables (gad.compare) and the plots. Resumable: a method whose run folder holds `done` is
# skipped, an unfinished one resumes from its last.pt (for a full MINUTES again); kill and rerun at will.
#   bash scripts/train_students.sh TEACHER.pt DATASET_ID [MINUTES] [RUNS_DIR] [TEACHER_RUN_DIR]
# TEACHER_RUN_DIR (the teacher's --log-dir, holding its log.csv) adds the teacher to the learning curves.
# Environment: METHODS (default: all six, in this order), PRESET (recommended, the default: gad.train's
# defaults; paper: the paper's exact form), WARMSTART=N (a DAgger warm start of N iterations for the RL
# methods gad, gad-sd, sd-motion, sd-full; default: the preset's), FADE=M (its imitation loss then fades to 0
# over M iterations; default N), W_TEACHER=W (weight of the teacher discriminator's reward for gad, gad-sd and
# sd-full; default: the preset's), KEEP_EVERY=N (also keep model_<iteration>.pt every N iterations).
# With a dataset, compare adds the style columns (gad.metrics.style_metric).
set -euo pipefail
cd "$(dirname "$0")/.."
teacher="$1"; dataset="$2"; minutes="${3:-30}"; runs="${4:-runs/students}"; teacher_run="${5:-}"
methods=(${METHODS:-gad gad-sd dagger sd-motion sd-full dagger-style}); warm="${WARMSTART:-}"; fade="${FADE:-$warm}"; preset="${PRESET:-recommended}"; wt="${W_TEACHER:-}"; keep="${KEEP_EVERY:-0}"
. .venv/bin/activate 2>/dev/null || true
mkdir -p "$runs"
for m in "${methods[@]}"; do
  if [ -f "$runs/$m/done" ]; then echo "skip $m (done)"; continue; fi
  resume=(); [ -f "$runs/$m/last.pt" ] && resume=(--resume "$runs/$m/last.pt")
  extra=(); case "$m" in dagger|dagger-style) ;; *) [ -n "$warm" ] && extra=(--warmstart "$warm" --set "warmstart_fade=$fade");; esac
  case "$m" in gad|gad-sd|sd-full) [ -n "$wt" ] && extra+=(--w-teacher "$wt");; esac
  echo "== $m ($minutes min)"
  nice -n 5 python -m gad.train --method "$m" --teacher "$teacher" --dataset "$dataset" --envs 128 --preset "$preset" \
    --time-limit "$((minutes * 60))" --log-dir "$runs/$m" --keep-every "$keep" "${resume[@]}" "${extra[@]}" > "$runs/$m.log" 2>&1
  touch "$runs/$m/done"
done
done_runs=(); for m in dagger gad-sd sd-motion sd-full dagger-style gad; do [ -f "$runs/$m/last.pt" ] && done_runs+=("$runs/$m"); done
python -m gad.compare "$teacher" "${done_runs[@]/%//last.pt}" --dataset "$dataset" --json "$runs/compare.json" | tee "$runs/compare.txt"
curves=(); [ -n "$teacher_run" ] && curves=("teacher=$teacher_run")
python -m gad.plots curves "${curves[@]}" "${done_runs[@]}" --out "$runs/learning_curves.png"
python -m gad.plots compare "$runs/compare.json" --out "$runs/comparison.png"
