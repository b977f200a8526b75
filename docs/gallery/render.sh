#!/usr/bin/env bash
# Renders the README gallery thumbnails (bdpt, reduced resolution). From the repository root:
#   bash docs/gallery/render.sh
set -euo pipefail
cargo build --release --quiet
v=target/release/veach
r() { "$v" render "scenes/$1.json" --integrator bdpt --resolution "$2" --spp "$3" -o "docs/gallery/$1.exr" --quiet; rm -f "docs/gallery/$1.exr"; }
r cornell-box 192x192 128
r cornell-caustic 192x192 128
r veach-mis 288x192 64
r veach-bidir 256x192 48
r water-caustic 256x192 64
r point-caustic 256x192 96
