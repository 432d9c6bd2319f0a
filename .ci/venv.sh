# Sourced by docs/demo and tests/run (the two README commands): creates .venv at the repo root when missing and
# (re)installs the project when pyproject.toml changed since the last install.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
STAMP="$VENV/.pdqik-installed"
if [ ! -x "$VENV/bin/python" ]; then
  echo "creating $VENV" >&2
  python3 -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || [ "$REPO/pyproject.toml" -nt "$STAMP" ]; then
  echo "installing pdqik and its dependencies into $VENV (log: $VENV/install.log)" >&2
  # pip's and setuptools' chatter goes to the log; on a failure the log's end is shown
  if ! { "$VENV/bin/python" -m pip install --upgrade pip "setuptools>=77" wheel &&
         "$VENV/bin/python" -m pip install -e "$REPO[test]"; } >"$VENV/install.log" 2>&1; then
    tail -n 40 "$VENV/install.log" >&2
    echo "installing pdqik failed; the whole log is $VENV/install.log" >&2
    exit 1
  fi
  touch "$STAMP"
fi
export RERUN_ANALYTICS=off  # keep Rerun's telemetry off on every run we start
# The type checker reads the package as it is installed, through the same folder mapping as
# pyproject.toml's [tool.setuptools] package-dir: a tree of symlinks, refreshed on every run.
TYPECHECK="$VENV/typecheck/pdqik"
mkdir -p "$TYPECHECK"
for pair in proto:proto common:proto/common client:client server:server bench:bench; do
  ln -sfn "$REPO/${pair#*:}" "$TYPECHECK/${pair%%:*}"
done
