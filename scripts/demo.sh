#!/usr/bin/env bash
# Builds and installs persp, then renders the built-in demo scene to demo.png.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
.venv/bin/persp demo -o demo.png "$@"
