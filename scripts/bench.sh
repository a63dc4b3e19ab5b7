#!/usr/bin/env bash
# persp against Mesa's llvmpipe and Mitsuba 3, side by side (issues 3, 17). One command from a
# clean clone:
#
#     scripts/bench.sh [--scenes S1,S3] [--frames 10] [--threads 1,2] [--quick] [--markdown] [--no-mitsuba]
#
# It installs what the bench needs into its own environment, then runs bench/bench.py with the
# arguments given: Debian's Mesa EGL/GL packages (for a surfaceless llvmpipe context; needs root,
# skipped when they are already there), a venv at bench/.venv with moderngl, glcontext and numpy,
# and persp built from this checkout (pip + maturin, release profile; needs the Rust toolchain);
# Mitsuba 3 (pip's mitsuba wheel, its LLVM backend on the system's libLLVM) in a venv of its own at
# bench/.venv-mitsuba, unless --no-mitsuba is given; if that install fails the bench runs without
# Mitsuba and says so. Not part of CI. Set BENCH_SKIP_BUILD=1 to reuse the persp already
# installed in bench/.venv.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/bench/.venv"
python="${PYTHON:-python3}"

# libegl1 + libgl1: the GL/EGL dispatch (glvnd); libegl-mesa0: Mesa's EGL (surfaceless and
# device platforms); libgl1-mesa-dri: the gallium drivers, llvmpipe among them; libgbm1: needed
# by Mesa's EGL.
packages=(libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libgbm1)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$' || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    echo "bench: installing ${missing[*]}" >&2
    sudo_cmd=()
    [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update
    "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "bench: creating $venv" >&2
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet moderngl glcontext numpy
if [ "${BENCH_SKIP_BUILD:-0}" != 1 ]; then
    echo "bench: building persp from $root (release)" >&2
    "$venv/bin/python" -m pip install --quiet --force-reinstall --no-deps "$root"
fi

no_mitsuba=0
for a in "$@"; do [ "$a" = --no-mitsuba ] && no_mitsuba=1; done
mitsuba_venv="$root/bench/.venv-mitsuba"
extra=()
if [ "$no_mitsuba" = 0 ]; then
    if { [ -x "$mitsuba_venv/bin/python" ] || "$python" -m venv "$mitsuba_venv"; } \
        && "$mitsuba_venv/bin/python" -m pip install --quiet mitsuba numpy; then
        :
    else
        echo "bench: WARNING: installing Mitsuba 3 into $mitsuba_venv failed (output above);" \
             "running without it (pass --no-mitsuba to skip the attempt)" >&2
        extra=(--no-mitsuba)
    fi
fi

# numpy's OpenBLAS threads spin for a while after each call (the bench's checks call it), taking
# cycles from both renderers; one BLAS thread unless the caller says otherwise.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
exec "$venv/bin/python" "$root/bench/bench.py" "$@" "${extra[@]}"
