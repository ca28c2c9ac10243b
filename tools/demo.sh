#!/usr/bin/env bash
# The README's first command (`make demo`): the chapter 5 / 6.2.1 comparison on the simulated plant.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
exec python tools/demo.py "$@"
