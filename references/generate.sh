#!/usr/bin/env bash
# Regenerates the committed references: one per scene in scenes/, at reduced resolution, with bdpt, for a
# fixed wall-time budget each, and records them in references/manifest.json.
# Usage: bash references/generate.sh [SECONDS_PER_SCENE]   (from the repository root)
set -euo pipefail
secs=${1:-120}
cargo build --release --quiet
v=target/release/veach
declare -A res=(
  [cornell-box]=128x128
  [cornell-caustic]=128x128
  [veach-mis]=192x128
  [veach-bidir]=128x96
  [water-caustic]=128x96
  [point-caustic]=128x96
)
for s in cornell-box cornell-caustic veach-mis veach-bidir water-caustic point-caustic; do
  "$v" reference "scenes/$s.json" --integrator bdpt --time "$secs" --resolution "${res[$s]}" \
    --seed 1 -o "references/$s.exr" --checkpoint "references/.$s.checkpoint.exr" \
    --manifest references/manifest.json --quiet
done
