#!/usr/bin/env bash
# The main job: set up, then simulate and render the default scene, the candy ocean pour, into outputs/candy_ocean/
# (replacing the demo's earlier run there, whole).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/warpsph run configs/candy_ocean.yaml --overwrite "$@"
