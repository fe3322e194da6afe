#!/usr/bin/env bash
# Installs the JS test clients (tests/js/package-lock.json) into BUILD_DIR/js, once per lock:
# `npm ci` only when the lock differs from the one installed. The scripts are copied beside
# node_modules by CMake, because ES modules resolve packages from the script's own folder.
#
#   tests/js/npm_setup.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1/tests/js
dst=$2/js
command -v node >/dev/null || { echo "npm_setup: node is not installed (scripts/packages.txt: nodejs)" >&2; exit 1; }
mkdir -p "$dst"
if [[ -f "$dst/installed.lock.json" ]] && cmp -s "$src/package-lock.json" "$dst/installed.lock.json" &&
   [[ -d "$dst/node_modules" ]]; then
  echo "npm_setup: $dst/node_modules is up to date"
  exit 0
fi
cp "$src/package.json" "$src/package-lock.json" "$dst/"
(cd "$dst" && npm ci --no-audit --no-fund --loglevel=error)
cp "$src/package-lock.json" "$dst/installed.lock.json"
echo "npm_setup: installed $(ls "$dst/node_modules" | wc -l) packages into $dst/node_modules"
