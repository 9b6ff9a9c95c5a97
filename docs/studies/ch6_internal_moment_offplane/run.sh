#!/usr/bin/env bash
# Ch. 6 cases with the plate 0.3 units off the fine lattice's mid-plane (docs/STUDIES.md, "Ch. 6").
cd /work/main
for c in "$@"; do
  RAYON_NUM_THREADS=1 nice -n 19 runs/bin2/coordinator study studies/ch6_internal_moment.toml \
    --out runs/ch6off --case "$c" --set 'coordinator.plate_position=[28.0, 48.0, 64.3]' --quiet \
    >> runs/ch6off/log 2>&1
  echo "$(date +%T) $c rc=$?" >> runs/ch6off/log
done
