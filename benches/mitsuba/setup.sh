#!/usr/bin/env bash
# Installs what benches/sidebyside.py needs to run Mitsuba 3 beside veach (not part of CI):
#   1. Mitsuba 3.9 and numpy from PyPI (into the Python named by $PYTHON, default python3);
#   2. Debian's libllvm19, unpacked (not installed) into target/mitsuba/llvm19: Mitsuba's llvm_* variants
#      (Dr.Jit's LLVM backend) fail to compile their kernels with Debian 12's default libLLVM 14/15, and Dr.Jit
#      loads the library named by DRJIT_LIBLLVM_PATH instead;
#   3. checks that scalar_rgb and llvm_ad_rgb both render a small scene.
# Run from anywhere: paths are relative to the repository. Needs apt (Debian/Ubuntu with a libllvm19 package:
# Debian 12 "bookworm" has 1:19.1.7-3~deb12u1) and the network to PyPI and Debian's archive. Idempotent.
# Prints the `export DRJIT_LIBLLVM_PATH=...` line at the end; sidebyside.py finds the unpacked library by
# itself when the variable is not set.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
py="${PYTHON:-python3}"
dest="$repo/target/mitsuba/llvm19"
lib="$dest/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"

if ! "$py" -c 'import mitsuba, numpy, sys; sys.exit(not mitsuba.__version__.startswith("3.9"))' 2>/dev/null; then
    "$py" -m pip install 'mitsuba>=3.9,<3.10' numpy
fi

if [ ! -e "$lib" ]; then
    if ! apt-cache show libllvm19 >/dev/null 2>&1; then
        apt-get update
    fi
    tmp="$(mktemp -d)"
    # apt's sandbox user must be able to write the download directory
    chmod 777 "$tmp"
    (cd "$tmp" && apt-get download libllvm19)
    mkdir -p "$dest"
    dpkg -x "$tmp"/libllvm19_*.deb "$dest"
    rm -rf "$tmp"
    # libLLVM's own dependencies are ordinary system libraries; report the ones missing
    for dep in $(apt-cache depends libllvm19 | awk '/Depends:/ {print $2}'); do
        dpkg -s "$dep" >/dev/null 2>&1 || echo "missing dependency of libllvm19: apt-get install $dep" >&2
    done
fi
[ -e "$lib" ] || { echo "setup.sh: $lib was not unpacked" >&2; exit 1; }

export DRJIT_LIBLLVM_PATH="$lib"
"$py" - <<'PY'
import mitsuba as mi
for variant in ("scalar_rgb", "llvm_ad_rgb"):
    mi.set_variant(variant)
    img = mi.render(mi.load_dict(mi.cornell_box()), spp=4)
    mean = float(sum(mi.TensorXf(img).numpy().ravel()) / img.shape[0] / img.shape[1] / img.shape[2])
    assert mean > 0.01, f"{variant}: a black image"
    print(f"mitsuba {mi.__version__} {variant}: renders (cornell_box, 4 spp, mean {mean:.3f})")
PY
echo "export DRJIT_LIBLLVM_PATH=$lib"
