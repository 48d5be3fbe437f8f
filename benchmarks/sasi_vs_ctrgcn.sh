#!/usr/bin/env bash
# SASI + CTR-GCN vs CTR-GCN on the synthetic benchmark, CPU-sized, the same budget for both
# (recipes/quick/*.yaml: recipes/quickstart.yaml's CTR-GCN, T = 48, 6 epochs of 25 batches of 32), trained
# on 100% of each sequence and tested at OR 25/50/75/100. Three arms: CTR-GCN alone, SASI with ground-truth sub-actions,
# SASI with the frozen quick FACT segmenter (trained first if runs/segmenter/fact_quick has no checkpoint).
#
#   benchmarks/sasi_vs_ctrgcn.sh                 # seed 0, all arms, one after the other
#   SEEDS="0 1 2" ARMS="ctrgcn sasi_ctrgcn_gt" PARALLEL=1 benchmarks/sasi_vs_ctrgcn.sh
#   SUMMARY_ONLY=1 SEEDS="0 1" benchmarks/sasi_vs_ctrgcn.sh   # only the table of the runs already there
#
# Each run writes runs/quick/<arm>/seed<S>/version_<n>/test_results.json; the table (top-1 %, mean over the
# seeds) is printed and written to runs/quick/sasi_vs_ctrgcn.md. One torch thread per run: on a shared
# 2-core machine oversubscribed threads made a training step ~30x slower.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
SEEDS=${SEEDS:-0}
ARMS=${ARMS:-"ctrgcn sasi_ctrgcn_gt sasi_ctrgcn"}
PARALLEL=${PARALLEL:-0}
SUMMARY_ONLY=${SUMMARY_ONLY:-0}
export HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 JSONARGPARSE_DEPRECATION_WARNINGS=off
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}

if [ "$SUMMARY_ONLY" != 1 ] && [[ " $ARMS " == *" sasi_ctrgcn "* ]] && [ -z "$(find runs/segmenter/fact_quick -name '*.ckpt' 2>/dev/null)" ]; then
  echo "no quick FACT checkpoint: training it (recipes/segmenter/fact_quick.yaml)"
  "$PY" -m sasi_zoo fit recipes/segmenter/fact_quick.yaml --trainer.enable_progress_bar false
fi

run() {  # arm seed
  local out="runs/quick/$1/seed$2"
  mkdir -p "$out"
  "$PY" -m sasi_zoo fit "recipes/quick/$1.yaml" --seed_everything "$2" --trainer.default_root_dir "$out" \
    --trainer.enable_progress_bar false >"$out/fit.log" 2>&1 && echo "done: $1 seed $2" \
    || { echo "FAILED: $1 seed $2 (see $out/fit.log)"; return 1; }
}

pids=()
status=0
if [ "$SUMMARY_ONLY" != 1 ]; then
  for seed in $SEEDS; do
    for arm in $ARMS; do
      if [ "$PARALLEL" = 1 ]; then run "$arm" "$seed" & pids+=($!); else run "$arm" "$seed" || status=1; fi
    done
  done
fi
for pid in "${pids[@]}"; do wait "$pid" || status=1; done

"$PY" - "$ARMS" "$SEEDS" <<'PYEOF'
import glob, json, os, statistics, sys
arms, seeds = sys.argv[1].split(), sys.argv[2].split()
tags = ["or25", "or50", "or75", "or100"]
lines = ["| model | " + " | ".join(f"OR {t[2:]}%" for t in tags) + " | seeds |", "|---" * (len(tags) + 2) + "|"]
for arm in arms:
    per_tag = {t: [] for t in tags}
    for seed in seeds:
        files = sorted(glob.glob(f"runs/quick/{arm}/seed{seed}/version_*/test_results.json"), key=os.path.getmtime)
        if files:
            metrics = json.load(open(files[-1]))["metrics"]
            for t in tags:
                per_tag[t].append(100 * metrics[t]["top1"])
    cells = []
    for t in tags:
        v = per_tag[t]
        cells.append("n/a" if not v else f"{statistics.mean(v):.2f}" + (f" ± {statistics.stdev(v):.2f}" if len(v) > 1 else ""))
    lines.append(f"| {arm} | " + " | ".join(cells) + f" | {len(per_tag['or25'])} |")
table = "\n".join(lines)
print(table)
os.makedirs("runs/quick", exist_ok=True)
open("runs/quick/sasi_vs_ctrgcn.md", "w").write(table + "\n")
PYEOF
exit $status
