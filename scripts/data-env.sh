# Sourced by scripts/test and scripts/cross-test: the shared scenes some tests read
# (SEXTANT_DATA), and what runs without them. The tests that read them carry the CTest label
# needs-data (NEEDS_DATA in tests/*/CMakeLists.txt).

# data_setup ROOT: SEXTANT_DATA defaults to ROOT/../shared/data. Without the data,
# data_ctest_args leaves the needs-data tests out, except under CI=true, where they run (and
# fail, saying what they miss).
data_setup() {
  local root=$1
  if [[ -z "${SEXTANT_DATA:-}" && -d "$root/../shared/data" ]]; then
    SEXTANT_DATA=$(cd "$root/../shared/data" && pwd)
    export SEXTANT_DATA
  fi
  data_ctest_args=()
  data_missing=0
  if [[ -z "${SEXTANT_DATA:-}" || ! -d "$SEXTANT_DATA" ]]; then
    data_missing=1
    [[ "${CI:-}" == "true" ]] || data_ctest_args=(-LE needs-data)
  fi
}

# data_report BUILD_DIR: without the data, the tests of BUILD_DIR that did not run, and why.
data_report() {
  ((data_missing)) && [[ -f "$1/CTestTestfile.cmake" ]] || return 0
  local names
  names=$(ctest --test-dir "$1" -N -L needs-data 2>/dev/null | sed -n 's/^ *Test *#[0-9]*: /  /p')
  local count
  count=$(grep -c . <<< "$names" || true)
  echo
  if [[ "${CI:-}" == "true" ]]; then
    echo "scripts/test: no shared data at '${SEXTANT_DATA:-}' (SEXTANT_DATA): under CI=true the"
    echo "$count tests that read it ran and failed:"
  else
    echo "scripts/test: NOT RUN: $count tests of $1 read the shared scenes, and there are"
    local where="unset"
    [[ -n "${SEXTANT_DATA:-}" ]] && where="'$SEXTANT_DATA', not a folder"
    echo "none here (SEXTANT_DATA is $where, and"
    echo "../shared/data beside the checkout is missing). Everything else ran. README.md, \"The"
    echo "shared data\", says what the data is and where it comes from; then"
    echo "SEXTANT_DATA=/path/to/data scripts/test. Not run:"
  fi
  echo "$names"
}
