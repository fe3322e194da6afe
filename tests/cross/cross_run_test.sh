#!/usr/bin/env bash
# scripts/cross-run behaves as the program would: the current folder, arguments with spaces,
# the exit code, a signal sent to it (the program dies of it, and so does cross-run), a signal
# the program raises itself, and a child program of the same architecture (binfmt_misc).
# Uses the sysroot's own arm64 sh and sleep.
#
#   tests/cross/cross_run_test.sh SOURCE_DIR ARCH
set -uo pipefail
src=$1 arch=$2
source "$src/scripts/cross-env.sh"
cross_setup "$arch"
run=("$src/scripts/cross-run" "$arch")
sh=$cross_sysroot/bin/sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
check() {  # check NAME WANTED GOT
  if [[ "$2" == "$3" ]]; then echo "ok   $1"; else echo "FAIL $1: wanted '$2', got '$3'"; failures=$((failures + 1)); fi
}
readelf -h "$(realpath "$sh")" | grep -q AArch64 || { echo "FAIL: $sh is not an arm64 program"; exit 1; }

mkdir -p "$work/a folder"
got=$(cd "$work/a folder" && "${run[@]}" "$sh" -c 'pwd; printf "[%s]" "$@"' sh 'one two' '' three)
check "folder and arguments" "$work/a folder
[one two][][three]" "$got"

"${run[@]}" "$sh" -c 'exit 7'
check "exit code" 7 $?

"${run[@]}" "$sh" -c 'kill -SEGV $$'
check "a signal the program raises (SIGSEGV)" $((128 + 11)) $?

"${run[@]}" "$cross_sysroot/bin/sleep" 30 &
pid=$!
sleep 2
kill -TERM "$pid"
wait "$pid"
check "SIGTERM sent to cross-run reaches the program" $((128 + 15)) $?

# The program starts another arm64 program (as a daemon test starts sextantd).
got=$("${run[@]}" "$sh" -c "\"$cross_sysroot/bin/sh\" -c 'echo child \$0' ok")
check "an arm64 child program" "child ok" "$got"

printf 'hello\n' > "$work/in.txt"
got=$("${run[@]}" "$cross_sysroot/usr/bin/cat" < "$work/in.txt")
check "standard input" hello "$got"

((failures == 0)) && echo "cross_run_test: all checks pass" || { echo "cross_run_test: $failures failed"; exit 1; }
