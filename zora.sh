#!/usr/bin/env bash
# The zora command, run from a fresh checkout: sets up .venv on first use, then runs
# `zora "$@"`. Example: ./zora.sh run hanging-net --until-stable
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$root/scripts/bootstrap.sh"
exec "$root/.venv/bin/zora" "$@"
