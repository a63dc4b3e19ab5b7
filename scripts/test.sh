#!/usr/bin/env bash
# Builds and installs persp with its test dependencies, then runs every test: the Rust
# workspace's (unit, integration, doc) and the Python package's (pytest, which also runs the
# docstring and README examples: tests/test_docs.py), and checks the native module's type stubs
# (python/persp/_persp.pyi) against the built module. First, the formatting (rustfmt.toml) and
# the lints (clippy, every warning an error), which fail fastest.
# The same then runs in the portable build (the `simd` features off: no x86 intrinsics compiled,
# the code every other architecture runs); and, where the aarch64 standard library is installed
# (scripts/setup.sh adds it when rustup can), a check that the core compiles for aarch64.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo test --workspace --locked
.venv/bin/python -m pytest -q tests
.venv/bin/python -m mypy.stubtest persp._persp

# The portable build.
cargo test --workspace --locked --no-default-features
# Its Python package: the wheel built without `simd`, unpacked and put ahead of the installed
# one on the path (no second environment to install; child processes inherit the path).
portable=target/portable-python
rm -rf target/portable-wheel "$portable"
PATH="$PWD/.venv/bin:$PATH" maturin build --quiet --locked --no-default-features --out target/portable-wheel
.venv/bin/python -m zipfile -e target/portable-wheel/*.whl "$portable"
PYTHONPATH="$PWD/$portable" .venv/bin/python -c "import os, persp; assert persp.__file__.startswith(os.path.abspath('$portable')), persp.__file__"
PYTHONPATH="$PWD/$portable" .venv/bin/python -m pytest -q tests

if rustup target list --installed 2>/dev/null | grep -qx aarch64-unknown-linux-gnu; then
  cargo check --locked --target aarch64-unknown-linux-gnu -p persp-core
else
  echo "test.sh: the aarch64-unknown-linux-gnu target is not installed; skipping its check" >&2
fi
