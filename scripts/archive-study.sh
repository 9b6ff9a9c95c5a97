#!/usr/bin/env bash
# Copies into docs/studies/NAME what a study directory keeps in git: each finished case's
# summary.json, results.csv, results.json and the SVG figures (not the time series,
# checkpoints or fields: they are large). A study continues from it on any machine:
#   cp -r docs/studies/NAME runs/NAME && coordinator study studies/NAME.toml --out runs/NAME
# (finished cases are taken up, the rest run). Usage: scripts/archive-study.sh DIR NAME
set -euo pipefail
if [ $# -ne 2 ] || [ ! -d "$1/cases" ]; then
  echo "usage: $0 STUDY_DIR NAME (STUDY_DIR holds cases/ of a coordinator study)" >&2
  exit 2
fi
src=$1
dst="$(dirname "$0")/../docs/studies/$2"
mkdir -p "$dst/cases" "$dst/figures"
n=0
for s in "$src"/cases/*/summary.json; do
  [ -e "$s" ] || continue
  id=$(basename "$(dirname "$s")")
  mkdir -p "$dst/cases/$id"
  cp "$s" "$dst/cases/$id/summary.json"
  n=$((n + 1))
done
for f in results.csv results.json; do
  if [ -e "$src/$f" ]; then cp "$src/$f" "$dst/$f"; fi
done
for f in "$src"/figures/*.svg; do
  if [ -e "$f" ]; then cp "$f" "$dst/figures/"; fi
done
echo "$dst: $n finished cases"
