#!/usr/bin/env bash
# The Debian package (scripts/package): made from this build, lintian-clean, with Depends taken
# from the binaries, the layout an operator expects, a unit that systemd accepts and a shipped
# configuration that the shipped daemon accepts.
#
#   tests/install/package_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/sextant-package-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

# The package is made from the build under test, and lintian reports no errors.
if ! "$src/scripts/package" --build-dir "$build" --out "$work/out" > "$work/package.log" 2>&1; then
  cat "$work/package.log" >&2
  echo "FAIL: scripts/package failed" >&2
  exit 1
fi
cat "$work/package.log"
grep -q "lintian reports no errors" "$work/package.log" || fail "lintian did not run"
debs=("$work"/out/*.deb)
((${#debs[@]} == 1)) || { echo "FAIL: expected one .deb, got ${debs[*]}" >&2; exit 1; }
deb=${debs[0]}
version=$(dpkg-deb --field "$deb" Version)
# A cross build's package is for its target: its libraries, packages and dynamic loader cache
# are the sysroot's (and its programs run under qemu, by binfmt_misc).
sysroot=$(sed -n 's/^SEXTANT_SYSROOT:PATH=//p' "$build/CMakeCache.txt")
multiarch=$(sed -n 's/^SEXTANT_TARGET_TRIPLE:[A-Z]*=//p' "$build/CMakeCache.txt")
multiarch=${multiarch:-$(gcc -print-multiarch)}
if [[ -n "$sysroot" ]]; then
  arch=$(dpkg-architecture -qDEB_HOST_ARCH -t "$multiarch" 2> /dev/null)
  export QEMU_LD_PREFIX=$sysroot
  dpkg_root=(--admindir="$sysroot/var/lib/dpkg")
else
  arch=$(dpkg --print-architecture)
  dpkg_root=()
fi
[[ "$(basename "$deb")" == "sextant_${version}_${arch}.deb" ]] ||
  fail "file name $(basename "$deb") is not sextant_${version}_${arch}.deb"
[[ "$(dpkg-deb --field "$deb" Package)" == sextant ]] || fail "Package is not sextant"

# Depends comes from the binaries: every shared library the two programs load is provided by a
# package that Depends names.
depends=$(dpkg-deb --field "$deb" Depends)
# The package names Depends lists (alternatives included), one per line.
depends_names=$(tr ',|' '\n\n' <<< "$depends" | awk 'NF {print $1}')
dpkg -x "$deb" "$work/root"
root=$work/root
if [[ -n "$sysroot" ]]; then
  ldconfig -p -C "$sysroot/etc/ld.so.cache" > "$work/ldconfig.txt"
else
  ldconfig -p > "$work/ldconfig.txt"
fi
# owner_of PATH: the package that ships PATH, under any of its names (merged /usr: dpkg may know
# /lib/x/libc.so.6 while the link resolves to /usr/lib/x/libc.so.6).
owner_of() {
  local real candidate
  if [[ -n "$sysroot" ]]; then
    real=/$(realpath --relative-to="$(realpath "$sysroot")" "$(realpath "$sysroot$1")")
  else
    real=$(readlink -f "$1")
  fi
  for candidate in "$1" "$real" "${real#/usr}" "/usr${1#/usr}"; do
    dpkg "${dpkg_root[@]}" -S "$candidate" 2> /dev/null | sed -n '1s/:.*//p' | grep . && return 0
  done
  return 1
}
plugin=usr/lib/$multiarch/sextant/libsextant_opencv_codecs.so
for program in usr/bin/sextant usr/sbin/sextantd "$plugin"; do
  [[ -f "$root/$program" ]] || { fail "$program is missing"; continue; }
  for soname in $(readelf -d "$root/$program" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    path=$(awk -v s="$soname" '$1 == s {print $NF; exit}' "$work/ldconfig.txt")
    [[ -n "$path" ]] || { fail "$program needs $soname, which ldconfig does not know"; continue; }
    owner=$(owner_of "$path" || true)
    [[ -n "$owner" ]] || { fail "$program loads $path, which no package owns"; continue; }
    # The owner itself, or a virtual package it provides (shlibs may name either).
    names=$(printf '%s\n' "$owner"
      dpkg-query "${dpkg_root[@]}" -W -f='${Provides}' "$owner" | tr ',' '\n' | awk 'NF {print $1}')
    grep -qxFf <(echo "$names") <<< "$depends_names" ||
      fail "$program loads $soname from package $owner, which Depends does not name: $depends"
  done
  if readelf -S "$root/$program" | grep -q '\.debug_info'; then fail "$program is not stripped"; fi
done

# The layout: programs, unit, configuration, IDL, docs and man pages.
for file in usr/bin/sextant-colmap-triangulate usr/bin/sextant-colmap-register-queries \
  usr/lib/systemd/system/sextant.service etc/sextant/sextant.yaml \
  etc/sextant/dds/sextant-loopback.xml etc/sextant/dds/sextant-lan.xml \
  etc/sextant/dds/cyclone-loopback.xml usr/share/sextant/idl/sextant.idl \
  usr/share/sextant/view/index.html usr/share/sextant/view/view.js \
  usr/share/sextant/systemd/sextant-security.conf \
  usr/share/doc/sextant/copyright usr/share/doc/sextant/changelog.gz \
  usr/share/doc/sextant/daemon.md usr/share/man/man1/sextant.1.gz \
  usr/share/man/man8/sextantd.8.gz usr/share/man/man1/sextant-colmap-triangulate.1.gz \
  usr/share/man/man1/sextant-colmap-register-queries.1.gz; do
  [[ -f "$root/$file" ]] || fail "$file is missing"
done
# The man pages come from --help: every subcommand has its section.
man -l "$root/usr/share/man/man1/sextant.1.gz" 2> /dev/null | grep -q "sextant map build" ||
  fail "sextant(1) has no section for 'sextant map build'"
man -l "$root/usr/share/man/man8/sextantd.8.gz" 2> /dev/null | grep -q -- "--check-config" ||
  fail "sextantd(8) does not show --check-config"
man -l "$root/usr/share/man/man1/sextant.1.gz" 2> /dev/null | grep -q "sextant security create-enclave" ||
  fail "sextant(1) has no section for 'sextant security create-enclave'"
# The security drop-in names the installed sextantd and enforces an enclave.
grep -q "^ExecStart=/usr/sbin/sextantd .*--enclave %d" "$root/usr/share/sextant/systemd/sextant-security.conf" ||
  fail "sextant-security.conf does not run /usr/sbin/sextantd --enclave %d"
# The docs the unit points to exist where it says.
doc=$(sed -n 's#^Documentation=file://##p' "$root/usr/lib/systemd/system/sextant.service")
[[ -f "$root$doc" ]] || fail "the unit's Documentation $doc is not in the package"

# Every file under /etc is a conffile, and nothing else is.
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$work" ./conffiles
diff <(sort "$work/conffiles") <(cd "$root" && find etc -type f | sed 's#^#/#' | sort) ||
  fail "conffiles differ from the files under /etc (left: conffiles)"

# Maintainer scripts: valid sh, and they neither enable nor start the service.
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$work" ./postinst ./prerm ./postrm
for script in postinst prerm postrm; do
  sh -n "$work/$script" || fail "$script is not valid sh"
done
if grep -v '^ *#' "$work/postinst" |
  grep -nE 'deb-systemd-helper +enable|deb-systemd-invoke +(start|restart)|systemctl +(enable|start)'; then
  fail "postinst enables or starts the service"
fi
grep -q 'deb-systemd-helper update-state sextant.service' "$work/postinst" ||
  fail "postinst does not record the unit's state with deb-systemd-helper"

# systemd accepts the unit: verified inside a root that holds the package, the system's units
# (sysinit.target and the like) and the commands the unit runs.
mkdir -p "$work/units/usr/lib/systemd/system" "$work/units/usr/bin"
cp -a /usr/lib/systemd/system/. "$work/units/usr/lib/systemd/system/"
cp -a "$root/." "$work/units/"
cp /usr/bin/kill "$work/units/usr/bin/kill"
ln -sfn usr/bin "$work/units/bin"
ln -sfn usr/lib "$work/units/lib"
if ! systemd-analyze verify --root="$work/units" /usr/lib/systemd/system/sextant.service \
  > "$work/verify.log" 2>&1 || [[ -s "$work/verify.log" ]]; then
  cat "$work/verify.log" >&2
  fail "systemd-analyze verify rejects or warns about the unit"
fi

# The installed daemon accepts the installed configuration, and reports the package's version.
"$root/usr/sbin/sextantd" --check-config --config "$root/etc/sextant/sextant.yaml" ||
  fail "sextantd --check-config rejects the shipped /etc/sextant/sextant.yaml"
"$root/usr/sbin/sextantd" --version | grep -q "sextantd ${version%%+*}" ||
  fail "sextantd --version does not match the package's version $version"

# Started through PATH (argv[0] a bare name), the unpacked daemon finds the unpacked OpenCV
# codecs plugin for a video replay, and not the one in this build tree.
printf 'not really a video' > "$work/clip.avi"
printf 'source:\n  type: replay\n  replay:\n    path: %s\nmap: %s\n' "$work/clip.avi" \
  "$work/none.smap" > "$work/video.yaml"
if ! loaded=$(cd "$work" && PATH="$root/usr/sbin:$PATH" LD_DEBUG=files \
  sextantd --check-config --config "$work/video.yaml" 2>&1); then
  echo "$loaded" | tail -5 >&2
  fail "sextantd --check-config of a video replay fails in the unpacked tree"
fi
grep -q "file=$root/usr/lib/.*/sextant/libsextant_opencv_codecs.so" <<< "$loaded" ||
  fail "sextantd did not load the unpacked OpenCV codecs plugin"
if SEXTANT_OPENCV_CODECS=/nonexistent.so "$root/usr/sbin/sextantd" --check-config \
  --config "$work/video.yaml" > "$work/missing.log" 2>&1 ||
  ! grep -q "OpenCV codecs plugin" "$work/missing.log"; then
  fail "sextantd --check-config accepts a video replay without the plugin"
fi

if ((failures > 0)); then
  echo "$failures check(s) failed" >&2
  exit 1
fi
echo "package_test: $(basename "$deb") passes"
