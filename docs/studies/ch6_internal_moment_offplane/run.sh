#!/usr/bin/env bash
# The Ch. 6 cases of this folder: studies/ch6_internal_moment.toml with the plate 0.3 units
# above the fine lattice's mid-plane (docs/STUDIES.md, "Ch. 6"), one case at a time on one core.
# Usage (from the repository root, after `cargo build --release`):
#   docs/studies/ch6_internal_moment_offplane/run.sh OUT "d=0.6,phi=2" "d=1,phi=2" ...
set -euo pipefail
out=$1
shift
for c in "$@"; do
  RAYON_NUM_THREADS=1 target/release/coordinator study studies/ch6_internal_moment.toml \
    --out "$out" --case "$c" --set 'coordinator.plate_position=[28.0, 48.0, 64.3]' --quiet
done
