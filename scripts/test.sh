#!/usr/bin/env bash
# Builds and installs persp with its test dependencies, then runs every test: the Rust
# workspace's (unit, integration, doc) and the Python package's (pytest, which also runs the
# docstring and README examples: tests/test_docs.py), and checks the native module's type stubs
# (python/persp/_persp.pyi) against the built module.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
cargo test --workspace --locked
.venv/bin/python -m pytest -q tests
.venv/bin/python -m mypy.stubtest persp._persp
