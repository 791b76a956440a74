#!/usr/bin/env bash
# Every test, from a fresh checkout: sets up .venv on first use, then lints (ruff) and
# runs the whole pytest suite on every core (pytest-xdist; installing Debian's chromium
# for the browser tests if missing). `./test.sh --fast` leaves out the slow tests (long
# model runs, the browser). Extra arguments go to pytest (e.g. ./test.sh -k spring).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$root/scripts/bootstrap.sh" view,bim,test
# One numba thread per worker: the workers already fill the cores (with two threads each the
# fine QuadMesher test took 116 s beside the other worker, with one 76-81 s; the suite in a
# fresh clone 5:07, now 4:45); test_any_thread_count_gives_the_same_bits runs the shipped
# models with every thread count in a process of its own
export NUMBA_NUM_THREADS=1
# the numba kernels compiled once into numba's cache while the browser is checked, so the
# workers and the servers they start load them (in a fresh clone the suite took 5:00, each
# worker and early server compiling them again; see scripts/compile_kernels.py)
"$root/.venv/bin/python" "$root/scripts/compile_kernels.py" &
compiling=$!
"$root/scripts/browser.sh"
cd "$root"
.venv/bin/ruff check zora tests benchmarks
wait "$compiling" || echo "zora: compiling the kernels beforehand failed; the tests show why" >&2
args=()
for a in "$@"; do
  if [ "$a" = "--fast" ]; then args+=(-m "not slow"); else args+=("$a"); fi
done
# tests spread one by one over the workers; those sharing a module fixture are grouped
# (xdist_group marks) so it is made once; settled models are shared through conftest.
exec .venv/bin/python -m pytest -n auto --dist loadgroup "${args[@]}"
