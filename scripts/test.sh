#!/usr/bin/env bash
# Install everything the test suite needs on a fresh machine, then run it.
# Debian's Chromium drives the browser tests (Playwright uses it by its executable path);
# Debian's PostgreSQL server runs the shared design-study tests (a throw-away cluster that
# the tests make, start and stop themselves; the package's own cluster is not used).
set -euo pipefail
cd "$(dirname "$0")/.."
missing=()
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
compgen -G '/usr/lib/postgresql/*/bin/initdb' >/dev/null || command -v initdb >/dev/null 2>&1 \
  || missing+=(postgresql)
if [ ${#missing[@]} -gt 0 ]; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "${missing[*]} not installed and apt-get is unavailable: the browser tests" \
      "(chromium) and the PostgreSQL tests (postgresql) will be skipped" >&2
  fi
fi
python -m pip install -q -e '.[test]'
python -m pytest -n 2 "$@"
