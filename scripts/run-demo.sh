#!/usr/bin/env bash
# The main job: set up, then simulate the default scene into outputs/<scene name>/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/warpsph run configs/dam_break.yaml "$@"
