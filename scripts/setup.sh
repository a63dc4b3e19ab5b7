#!/usr/bin/env bash
# Sets up a fresh machine for persp: a virtual environment in .venv (ignored by git) with the
# package built from this checkout (Rust via maturin) and, with --test, the test dependencies.
# Needs: python3 (>= 3.9) with venv, and cargo (Rust stable). Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."

extras=""
# The tests run persp.torch's too: torch comes with them (its Linux wheels pull the CUDA runtime
# packages, a few GB the first time; pip's cache serves later runs).
[ "${1:-}" = "--test" ] && extras="[test,torch]"

if ! command -v cargo >/dev/null; then
  echo "setup: cargo not found; install Rust (https://rustup.rs) first" >&2
  exit 1
fi
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "maturin>=1.9.4,<2.0" numpy
# --no-build-isolation: use the maturin just installed instead of fetching it again per build
# (its build hook runs `maturin` from PATH, hence the venv first on it).
export PATH="$PWD/.venv/bin:$PATH"
.venv/bin/python -m pip install --quiet --no-build-isolation ".${extras}"
# With --test: rustfmt and clippy (scripts/test.sh checks the formatting and the lints), and the
# aarch64 standard library, for scripts/test.sh's check that the core compiles
# there (skipped, with a note, where rustup or its download server is not reachable).
if [ -n "$extras" ] && command -v rustup >/dev/null; then
  rustup component add rustfmt clippy
  rustup target list --installed | grep -qx aarch64-unknown-linux-gnu ||
    rustup target add aarch64-unknown-linux-gnu ||
    echo "setup: could not install the aarch64-unknown-linux-gnu target; scripts/test.sh skips its check" >&2
fi
