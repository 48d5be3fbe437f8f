#!/usr/bin/env bash
# SASI's text branch on the synthetic benchmark (issue 9, items 5 and 7): a random CLIP-style tower against the
# pretrained Sentence-BERT encoder, and the fusion's pooled against token-level key/value side, all at ONE
# budget: recipes/quick/sasi_ctrgcn_gt.yaml (the quickstart-sized CTR-GCN, T = 48, 6 epochs of 25 batches of
# 32), trained on 100 % of each sequence, tested at OR 25/50/75/100. Sub-actions: the ground-truth source at a
# simulated segmentation accuracy (ACC, default 0.8, Table III's errors, error seed = seed), not the frozen
# FACT segmenter (too costly on the shared 2-core machine; see docs/text_branch.md). Arms:
#   random       the CLIP-style tower (width 64, 2 layers, 4 heads, CLIP's BPE), random init, trained
#   sbert        the pretrained all-MiniLM-L6-v2, frozen (the recipe's default), pooled key/value side
#   sbert_tokens the same with text_features tokens (the paper's token-level key/value side)
#
#   SEEDS="0 1 2" ARMS="random sbert" PARALLEL=2 ROOT=/work/data/synthetic benchmarks/text_branch.sh
#   JOBS="random:0 sbert:0 sbert_tokens:0" PARALLEL=2 benchmarks/text_branch.sh   # an explicit run order
#   SUMMARY_ONLY=1 SEEDS="0 1 2" ARMS="random sbert sbert_tokens" benchmarks/text_branch.sh
#
# Each run writes $OUT/<arm>/seed<S>/version_<n>/test_results.json and fit.log (with its wall time); the table
# (top-1 %, mean +- sd over the seeds) is printed and written to $OUT/text_branch.md. One torch thread per run.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python}
SEEDS=${SEEDS:-0}
ARMS=${ARMS:-"random sbert"}
PARALLEL=${PARALLEL:-1}
ROOT=${ROOT:-data/synthetic}
ACC=${ACC:-0.8}
OUT=${OUT:-runs/text_branch}
SUMMARY_ONLY=${SUMMARY_ONLY:-0}
export HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 JSONARGPARSE_DEPRECATION_WARNINGS=off
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
M=--model.init_args.model_args

arm_args() {  # sets ARGS for arm $1 (the recipe's own text branch is the sbert arm)
  case "$1" in
    random) ARGS=("$M.text_encoder" clip "$M.text_config" '{"width": 64, "layers": 2, "heads": 4}'
                  "$M.freeze_text" false) ;;
    sbert) ARGS=() ;;
    sbert_tokens) ARGS=("$M.text_features" tokens "$M.num_frames" 48) ;;  # the recipe's data.num_frames
    *) echo "unknown arm $1" >&2; return 1 ;;
  esac
}

run() {  # arm seed
  local out="$OUT/$1/seed$2"
  arm_args "$1"
  mkdir -p "$out"
  { /usr/bin/time -f "wall %e s, cpu %U s user + %S s sys" "$PY" -m sasi_zoo fit recipes/quick/sasi_ctrgcn_gt.yaml \
      --data.root "$ROOT" --seed_everything "$2" --model.init_args.error_seed "$2" \
      --model.init_args.segmentation_accuracy "$ACC" "${ARGS[@]}" --trainer.default_root_dir "$out" \
      --trainer.enable_progress_bar false; } >"$out/fit.log" 2>&1 && echo "done: $1 seed $2" \
    || { echo "FAILED: $1 seed $2 (see $out/fit.log)"; return 1; }
}

status=0
if [ "$SUMMARY_ONLY" != 1 ]; then
  jobs_list=()
  if [ -n "${JOBS:-}" ]; then  # an explicit order, e.g. JOBS="random:0 sbert:0 sbert_tokens:0"
    for job in $JOBS; do jobs_list+=("${job%%:*} ${job##*:}"); done
  else
    for seed in $SEEDS; do for arm in $ARMS; do jobs_list+=("$arm $seed"); done; done
  fi
  for job in "${jobs_list[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$PARALLEL" ]; do wait -n || status=1; done
    # shellcheck disable=SC2086  # "arm seed"
    run $job &
  done
  while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || status=1; done
fi

"$PY" - "$OUT" "$ARMS" "$SEEDS" <<'PYEOF'
import glob, json, os, re, statistics, sys
out, arms, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split()
tags = ["or25", "or50", "or75", "or100"]
lines = ["| arm | " + " | ".join(f"OR {t[2:]} %" for t in tags) + " | seeds | wall per run |", "|---" * 7 + "|"]
for arm in arms:
    per_tag, walls = {t: [] for t in tags}, []
    for seed in seeds:
        files = sorted(glob.glob(f"{out}/{arm}/seed{seed}/version_*/test_results.json"), key=os.path.getmtime)
        if not files:
            continue
        metrics = json.load(open(files[-1]))["metrics"]
        for t in tags:
            per_tag[t].append(100 * metrics[t]["top1"])
        found = re.findall(r"wall ([0-9.]+) s", open(f"{out}/{arm}/seed{seed}/fit.log").read())
        walls += [float(w) for w in found[-1:]]
    cells = []
    for t in tags:
        v = per_tag[t]
        cells.append("n/a" if not v else f"{statistics.mean(v):.1f}" + (f" ± {statistics.stdev(v):.1f}" if len(v) > 1 else ""))
    wall = f"{statistics.mean(walls) / 60:.0f} min" if walls else "n/a"
    lines.append(f"| {arm} | " + " | ".join(cells) + f" | {len(per_tag['or25'])} | {wall} |")
table = "\n".join(lines)
print(table)
os.makedirs(out, exist_ok=True)
open(f"{out}/text_branch.md", "w").write(table + "\n")
PYEOF
exit $status
