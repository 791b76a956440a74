#!/usr/bin/env bash
# Make sure Debian's chromium is installed for the browser tests (Playwright drives it;
# no browser is downloaded). Installs it with apt when missing and we may (root or sudo).
set -euo pipefail
browser="${ZORA_CHROMIUM:-/usr/bin/chromium}"
if [ -x "$browser" ]; then
  exit 0
fi
echo "zora: installing chromium for the browser tests (apt)" >&2
if [ "$(id -u)" = 0 ]; then
  sudo=""
elif command -v sudo >/dev/null 2>&1; then
  sudo="sudo"
else
  echo "zora: error: $browser is missing; install Debian's chromium (apt install chromium)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq >&2
$sudo apt-get install -y -qq --no-install-recommends chromium >&2
