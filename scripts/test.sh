#!/usr/bin/env bash
# Builds and installs persp with its test dependencies, then runs every test: the Rust
# workspace's (unit, integration, doc) and the Python package's (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
cargo test --workspace --locked
.venv/bin/python -m pytest -q tests
