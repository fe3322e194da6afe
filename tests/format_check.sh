#!/usr/bin/env bash
# Fails when a tracked C++ file differs from what clang-format (.clang-format) makes of it.
set -euo pipefail
cd "$1"
mapfile -t files < <(git ls-files '*.h' '*.cc' '*.h.in' 2>/dev/null | grep -v '\.in$' || true)
if ((${#files[@]} == 0)); then
  echo "no tracked C++ files found (not a git checkout?)" >&2
  exit 1
fi
clang-format --dry-run --Werror "${files[@]}"
echo "clang-format: ${#files[@]} files clean"
