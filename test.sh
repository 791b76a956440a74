#!/usr/bin/env bash
# Every test, from a fresh checkout: sets up .venv on first use, then lints (ruff) and
# runs the whole pytest suite (installing Debian's chromium for the browser tests if
# missing). Extra arguments go to pytest (e.g. ./test.sh -k spring).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$root/scripts/bootstrap.sh" view,bim,test
"$root/scripts/browser.sh"
cd "$root"
.venv/bin/ruff check zora tests benchmarks
exec .venv/bin/python -m pytest "$@"
