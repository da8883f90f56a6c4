#!/usr/bin/env bash
# Install everything the test suite needs on a fresh machine, then run it.
# Debian's Chromium drives the browser tests (Playwright uses it by its executable path).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
  else
    echo "chromium is not installed and apt-get is unavailable: browser tests will be skipped" >&2
  fi
fi
python -m pip install -q -e '.[test]'
python -m pytest -n 2 "$@"
