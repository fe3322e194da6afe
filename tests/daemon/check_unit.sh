#!/usr/bin/env bash
# The systemd unit as installed (configured by CMake), checked by systemd itself:
# `systemd-analyze verify` (syntax, directives, the ExecStart binary) and
# `systemd-analyze security --offline=true` (exposure score at most MAX_EXPOSURE).
# With DROPIN, the unit with that drop-in (sextant.service.d/), as systemd merges them.
#   check_unit.sh UNIT SEXTANTD MAX_EXPOSURE [DROPIN]
set -euo pipefail
unit=$1
sextantd=$2
max=$3
dropin=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# verify needs the ExecStart binary to exist: point it at this build's.
sed "s|^ExecStart=[^ ]*|ExecStart=$sextantd|" "$unit" > "$work/sextant.service"
if [[ -n "$dropin" ]]; then
  mkdir "$work/sextant.service.d"
  sed "s|^ExecStart=/[^ ]*|ExecStart=$sextantd|" "$dropin" > "$work/sextant.service.d/dropin.conf"
fi
# The folder in systemd's unit path, so that it reads the drop-in beside the unit.
export SYSTEMD_UNIT_PATH="$work:"
if ! out=$(systemd-analyze verify "$work/sextant.service" 2>&1) || [[ -n "$out" ]]; then
  echo "systemd-analyze verify found problems:"
  echo "$out"
  exit 1
fi
report=$(systemd-analyze security --offline=true "$work/sextant.service" 2>&1)
score=$(sed -n 's/.*Overall exposure level for sextant.service: \([0-9.]*\).*/\1/p' <<< "$report")
if [[ -z "$score" ]]; then
  echo "no exposure score in:"
  echo "$report"
  exit 1
fi
echo "systemd-analyze security: exposure $score (at most $max allowed)"
awk -v s="$score" -v m="$max" 'BEGIN { exit !(s <= m) }' || { echo "$report"; exit 1; }
