#!/usr/bin/env bash
# Unpacks Embree 3 (not installed) for benches/embree/compare.py, the side-by-side ray-kernel comparison of
# veach's BVH with Embree's rtcIntersect1 / rtcOccluded1 (not part of CI):
#   1. `apt-get download`s Debian 12 "bookworm"'s libembree3-3 and libembree-dev (3.13.5+dfsg-2), and those of
#      their runtime dependencies this system lacks (libtbb12, libtbbmalloc2), and `dpkg -x`es them into
#      target/embree/root;
#   2. builds benches/embree/driver.c against the unpacked headers and library (gcc -O2, rpath to the
#      library) into target/embree/driver.
# Run from anywhere: paths are relative to the repository. Needs apt and the network to Debian's archive once;
# later runs only rebuild the driver when driver.c changed. Idempotent. Prints the driver's path at the end.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
dest="$repo/target/embree"
root="$dest/root"
libdir="$root/usr/lib/x86_64-linux-gnu"
lib="$libdir/libembree3.so.3"
header="$root/usr/include/embree3/rtcore.h"

if [ ! -e "$lib" ] || [ ! -e "$header" ] || [ ! -e "$libdir/libtbb.so.12" ]; then
    if ! apt-cache show libembree3-3 >/dev/null 2>&1; then
        apt-get update
    fi
    pkgs="libembree3-3 libembree-dev"
    # Embree's runtime dependencies: libc6, libgcc-s1 and libstdc++6 are on every Debian system; TBB usually
    # is not. (libtbbbind's hwloc is loaded by TBB only if present, so it is left out.)
    for dep in libtbb12 libtbbmalloc2; do
        dpkg -s "$dep" >/dev/null 2>&1 || pkgs="$pkgs $dep"
    done
    tmp="$(mktemp -d)"
    # apt's sandbox user must be able to write the download directory
    chmod 777 "$tmp"
    # shellcheck disable=SC2086
    (cd "$tmp" && apt-get download $pkgs)
    mkdir -p "$root"
    for deb in "$tmp"/*.deb; do
        dpkg -x "$deb" "$root"
    done
    rm -rf "$tmp"
fi
[ -e "$lib" ] || { echo "setup.sh: $lib was not unpacked" >&2; exit 1; }
[ -e "$header" ] || { echo "setup.sh: $header was not unpacked" >&2; exit 1; }

driver="$dest/driver"
src="$repo/benches/embree/driver.c"
if [ ! -e "$driver" ] || [ "$src" -nt "$driver" ]; then
    # An old-style DT_RPATH (--disable-new-dtags), not a DT_RUNPATH: it also applies to libembree's own
    # dependency on libtbb, unpacked beside it when the system has none.
    gcc -std=c11 -O2 -Wall -Wextra -o "$driver" "$src" -I"$root/usr/include" \
        -L"$libdir" -l:libembree3.so.3 -Wl,--disable-new-dtags,-rpath,"$libdir" -lm
fi
"$driver" --version
echo "$driver"
