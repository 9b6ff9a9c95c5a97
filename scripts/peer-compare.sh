#!/usr/bin/env bash
# Interleaved speed comparison of the bulk kernel with a peer (lbmpy/pystencils' in-place AA
# D3Q19 TRT kernel), f32 and f64, same box and thread count, in one sitting: each repetition
# runs the peer once and `fluid bench --only periodic_box` once, so machine noise falls on both.
#
#   PEER_PYTHON=~/peer-lbmpy/.venv/bin/python PEER_BENCH=~/peer-lbmpy/bench.py \
#       scripts/peer-compare.sh [REPS] [OUT.jsonl]
#
# PEER_BENCH is a harness that builds the peer kernel with lbmpy's create_lb_function
# (LBMConfig(stencil=D3Q19, method=TRT, streaming_pattern='aa', zero_centered=True),
# CPU backend with OpenMP, g++ -Ofast -march=native) and prints one `JSON {...}` line per run
# with an `mlups` field; docs/method.md ("Speed") has the results and how they were taken.
set -euo pipefail
reps=${1:-3}
out=${2:-peer-compare.jsonl}
cd "$(dirname "$0")/.."
cargo build --release -p fluid >/dev/null
: > "$out"
for rep in $(seq 1 "$reps"); do
    "$PEER_PYTHON" "$PEER_BENCH" --size 128x128x128 --pattern aa --variant simd --mode kernel \
        --threads 2 --precision float32,float64 --reps 1 --steps 60 |
        sed -n 's/^JSON //p' | sed "s/^{/{\"who\": \"lbmpy\", \"pair\": $rep, /" >> "$out"
    target/release/fluid bench --json --only periodic_box,f32,f64 --reps 1 --threads 2 |
        python3 -c "import json,sys; r=json.load(sys.stdin); [print(json.dumps({'who':'flexswim','pair':$rep,'precision':c['precision'],'mlups':c['mlups'],'bandwidth_gbs':r['bandwidth_bytes_per_s']/1e9,'probe':r['bandwidth_probe']})) for c in r['cases']]" >> "$out"
done
python3 - "$out" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
for prec, name in (("f32", "float32"), ("f64", "float64")):
    ours = [r["mlups"] for r in rows if r["who"] == "flexswim" and r["precision"] == prec]
    peer = [r["mlups"] for r in rows if r["who"] == "lbmpy" and r["precision"] == name]
    print(f"{prec}: flexswim {statistics.median(ours):.1f} MLUPS {ours}, lbmpy "
          f"{statistics.median(peer):.1f} MLUPS {peer}, ratio of medians "
          f"{statistics.median(ours) / statistics.median(peer):.2f}")
PY
