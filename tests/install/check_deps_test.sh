#!/usr/bin/env bash
# The dependency check must catch a package missing from scripts/packages.txt: with
# libyaml-cpp-dev (the daemon's configuration parser) struck from the list it fails and names
# the package and who needs it; a listed package that is not installed fails too.
#   check_deps_test.sh SOURCE_DIR BUILD_DIR
set -uo pipefail
source_dir=$1 build_dir=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
expect() {  # expect NAME WANTED_STATUS PATTERN -- COMMAND...
  local name=$1 wanted=$2 pattern=$3; shift 4
  local status=0
  "$@" > "$tmp/out" 2>&1 || status=$?
  if [[ $status -ne $wanted ]] || ! grep -qE -- "$pattern" "$tmp/out"; then
    echo "FAIL $name: exit $status (wanted $wanted), output:"; cat "$tmp/out"
    failures=$((failures + 1))
  else
    echo "ok   $name: $(grep -m1 -E -- "$pattern" "$tmp/out")"
  fi
}

grep -vx 'libyaml-cpp-dev' "$source_dir/scripts/packages.txt" > "$tmp/no-yaml.txt"
expect "without libyaml-cpp-dev" 1 \
  "missing package libyaml-cpp-dev: header /usr/include/yaml-cpp/.*, needed by [^ ]+\.o" -- \
  "$source_dir/scripts/check-deps" "$build_dir" --packages "$tmp/no-yaml.txt"
# The library is pulled in by the -dev package only, so it is missing too, loaded by sextantd.
expect "its shared library too" 1 "missing package libyaml-cpp0.7: library .*, needed by .*sextantd" -- \
  "$source_dir/scripts/check-deps" "$build_dir" --packages "$tmp/no-yaml.txt"
{ cat "$source_dir/scripts/packages.txt"; echo "sextant-no-such-package"; } > "$tmp/extra.txt"
expect "a listed package that is not installed" 1 "sextant-no-such-package is listed .* not installed" -- \
  "$source_dir/scripts/check-deps" "$build_dir" --packages "$tmp/extra.txt"
expect "no build" 2 "not a built Ninja build" -- \
  "$source_dir/scripts/check-deps" "$tmp" --packages "$source_dir/scripts/packages.txt"
expect "the real list" 0 "all come from the" -- \
  "$source_dir/scripts/check-deps" "$build_dir"
echo "$((5 - failures)) passed, $failures failed"
((failures == 0))
