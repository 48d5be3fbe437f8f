#!/usr/bin/env bash
# The full-size CPU bench behind results/bench/ (issue 12), one command on a quiet machine:
#   OFFICIAL=/path/to/CTR-GCN benchmarks/cpu_bench.sh
# 1. every registered model at T = 500, batch 1, 2 threads (PRECISION: fp32, add bf16 on CPUs with
#    AVX512-BF16/AMX), the official CTR-GCN with our weights side by side, the EarlyRecognizer's sustained
#    update rate at 30 Hz: cpu.json / cpu.md;
# 2. CTR-GCN and SASI + CTR-GCN with SASI's segmenter on the input resampled to 125 frames:
#    cpu_segmenter125.json / .md (what a segmenter trained at 7.5 fps would cost);
# 3. the CTR-GCN inference variants of docs/speed.md (module path, fused, channels-last, bf16, official,
#    ONNX Runtime): ctrgcn_variants.jsonl.
set -euo pipefail
cd "$(dirname "$0")/.."
OFFICIAL=${OFFICIAL:?set OFFICIAL to a checkout of Uason-Chen/CTR-GCN}
OUT=${OUT:-results/bench}
PRECISION=${PRECISION:-fp32}
PY=${PY:-python}
export HF_HUB_OFFLINE=1
mkdir -p "$OUT"
# shellcheck disable=SC2086
"$PY" -m sasi_zoo bench --frames 500 --threads 2 --precision $PRECISION --warmup 1 --repeats 5 \
  --official-ctrgcn "$OFFICIAL" --stream-rate 30 --stream-seconds 2 --json "$OUT/cpu.json" --markdown "$OUT/cpu.md"
"$PY" -m sasi_zoo bench --models ctrgcn sasi_ctrgcn --frames 500 --threads 2 --segmenter-frames 125 --warmup 1 \
  --repeats 5 --json "$OUT/cpu_segmenter125.json" --markdown "$OUT/cpu_segmenter125.md"
"$PY" benchmarks/ctrgcn_speed.py --frames 500 --threads 2 --repeats 5 --official "$OFFICIAL" --onnx \
  > "$OUT/ctrgcn_variants.jsonl"
