#!/usr/bin/env bash
# Create or refresh the project's virtual environment in .venv (Python 3.11+), with the
# package installed in editable mode and the extras named in $1 (default: view,bim, what
# ./zora.sh needs; ./test.sh asks for view,bim,test). Re-runs pip only when pyproject.toml
# or the extras changed since the last install. Quiet: progress lines on stderr only.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
stamp="$venv/.zora-installed"
extras="${1:-view,bim}"

pick_python() {
  for candidate in "${PYTHON:-}" python3.11 python3.12 python3.13 python3; do
    [ -n "$candidate" ] || continue
    if command -v "$candidate" >/dev/null 2>&1 &&
       "$candidate" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
      echo "$candidate"; return 0
    fi
  done
  echo "zora: error: Python 3.11 or newer is needed (set PYTHON=/path/to/python3.11)" >&2
  return 1
}

want="$(sha256sum "$root/pyproject.toml" | cut -d' ' -f1)"
have=""
[ -f "$stamp" ] && have="$(cat "$stamp")"
if [ ! -x "$venv/bin/python" ]; then
  python="$(pick_python)"
  echo "zora: creating $venv with $python" >&2
  "$python" -m venv "$venv"
fi
# installed already with these extras (or more) for this pyproject.toml?
covered=1
for extra in ${extras//,/ }; do
  case " $have " in *" $want:"*"$extra"*) ;; *) covered=0 ;; esac
done
if [ "$covered" = 0 ]; then
  echo "zora: installing zora [$extras] into .venv (the first run takes a minute or two)" >&2
  log="$venv/.zora-install.log"
  if ! { "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
           --upgrade pip &&
         "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
           -e "$root[$extras]"; } >"$log" 2>&1; then
    cat "$log" >&2
    echo "zora: error: installing the packages failed (log above, also in $log)" >&2
    exit 1
  fi
  echo "$want:$extras" > "$stamp"
fi
