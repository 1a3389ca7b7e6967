# Sourced by the entries (table3.sh, fig10.sh, ...): train, evaluate and record runs.
#
# A run trains into $OUT/<artefact>/<row>/seed<S> (skipped once it has eval.json) and its record -- config.yaml,
# metrics.csv, eval*.json, command.txt (commit, then the overrides) -- is copied to $RESULTS/<artefact>/<row>/seed<S>.
# Every trained run is evaluated twice: eval.json on seed 12345 (training's own evaluation, the seed the recipes
# were chosen on) and eval_heldout.json on $EVAL_SEED (4242), a seed no recipe was chosen on: the headline figure.
# Full: SEEDS="0 1 2", the committed budgets, records in experiments/results/.
# QUICK=1: seed 0, $QUICK_EPISODES episodes (640), 100 evaluation episodes, everything under outputs/quick/
# (the committed records are left alone). Each trained run's policy is exported to $POLICIES/<row>/seed<S>.
# Every run: one thread (two side by side fit 2 cores), no progress bar, resume=auto (an entry killed midway
# continues each row from its last checkpoint when it is run again).
set -euo pipefail
PY=${PY:-python}
EVAL_SEED=${EVAL_SEED:-4242}
if [ "${QUICK:-0}" = 1 ]; then
  SEEDS=${SEEDS:-0}
  OUT=${OUT:-outputs/quick}
  RESULTS=${RESULTS:-outputs/quick/results}
  POLICIES=${POLICIES:-outputs/quick/policies}
  BUDGET="trainer.episodes=${QUICK_EPISODES:-640} trainer.eval_episodes=100 trainer.checkpoint_every=320"
  EPISODES=100
else
  SEEDS=${SEEDS:-0 1 2}
  OUT=${OUT:-outputs/experiments}
  RESULTS=${RESULTS:-experiments/results}
  POLICIES=${POLICIES:-experiments/policies}
  BUDGET=""
  EPISODES=1000
fi

# record SRC DEST: copy a run's record files; its command.txt was written when it was trained
record() {
  mkdir -p "$2"
  cp "$1"/.hydra/config.yaml "$2"/config.yaml
  cp "$1"/metrics.csv "$1"/eval*.json "$2"/
  if [ -f "$1"/command.txt ]; then cp "$1"/command.txt "$2"/; fi
}

# policy ROW SEED: the run's acting state (checkpoint export, ~1 MB) into $POLICIES/<row>/seed<S>, which evaluate
# reads as a run: every table number re-derived without training
policy() {
  local d=$POLICIES/$1/seed$2
  [ -f "$d/checkpoints/last.pt" ] || $PY -m smaddpg_trl.checkpoint export "$OUT/$1/seed$2" "$d" > /dev/null
}

# train ROW SEED overrides...   (ROW = <artefact>/<row>; QUICK=1 replaces a row's own trainer.episodes)
train() {
  local row=$1 s=$2; shift 2
  local args=() a
  for a in "$@"; do
    [ -n "$BUDGET" ] && [[ $a == trainer.episodes=* ]] && continue
    args+=("$a")
  done
  local d=$OUT/$row/seed$s
  if [ ! -f "$d/eval.json" ]; then  # command.txt: the commit it is trained at (kept across a resume), its overrides
    mkdir -p "$d"
    [ -f "$d/command.txt" ] || echo "$(git rev-parse --short HEAD 2>/dev/null || echo unknown) ${args[*]} seed=$s" \
      "$BUDGET" > "$d/command.txt"
    $PY -m smaddpg_trl.train "${args[@]}" seed="$s" $BUDGET trainer.threads=1 trainer.progress=false resume=auto \
      hydra.run.dir="$d"
  fi
  [ -f "$d/eval_heldout.json" ] || $PY -m smaddpg_trl.evaluate run_dir="$d" episodes=$EPISODES seed="$EVAL_SEED" \
    out=eval_heldout.json | tail -n 1
  record "$d" "$RESULTS/$row/seed$s"
  policy "$row" "$s"
}

# full_only ROW SEED overrides...: train a row the quick preset skips (a variant that is not a default, or an extra
# seed: it runs the default rows' code, so QUICK=1 checks nothing more with it)
full_only() { [ "${QUICK:-0}" = 1 ] || train "$@"; }

# evaluate ROW SEED NAME overrides...: evaluate a trained run into NAME (e.g. eval_n12.json) beside its eval.json
evaluate() {
  local row=$1 s=$2 name=$3; shift 3
  local d=$OUT/$row/seed$s
  [ -f "$d/$name" ] || $PY -m smaddpg_trl.evaluate run_dir="$d" episodes=$EPISODES "$@" out="$name" | tail -n 1
  mkdir -p "$RESULTS/$row/seed$s"
  cp "$d/$name" "$RESULTS/$row/seed$s/"
}

# scripted DEST overrides...: the classical baseline (Hungarian assignment + RVO / repulsion) into one json
scripted() {
  local f=$1; shift
  mkdir -p "$(dirname "$f")"
  [ -f "$f" ] || $PY -m smaddpg_trl.evaluate policy=scripted episodes=$EPISODES "$@" out="$f" | tail -c 200
}
