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
  echo "installing pdqik and its dependencies into $VENV" >&2
  "$VENV/bin/python" -m pip install --quiet --upgrade pip "setuptools>=77" wheel
  "$VENV/bin/python" -m pip install --quiet -e "$REPO[test]"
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
