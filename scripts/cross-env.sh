# Sourced by scripts/cross-build, cross-run and cross-test: what a target architecture is called
# in each tool, where its sysroot and build live, and how its programs run here (qemu-user).
#
#   cross_setup ARCH   sets cross_arch, cross_triple, cross_qemu, cross_sysroot, cross_build,
#                      or exits 2 naming the architectures there are
#   cross_qemu_ready   installs qemu-user from bookworm-backports when the one here is too old
#   cross_binfmt       makes the kernel start the target's programs through qemu (binfmt_misc),
#                      so that a test's child processes run too; returns 1 when it cannot
#   cross_sysroot_ready  true when the cached sysroot matches scripts/packages-<arch>.txt

cross_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

cross_setup() {
  case "${1:-}" in
    arm64)
      cross_arch=arm64
      cross_triple=aarch64-linux-gnu
      cross_qemu=qemu-aarch64-static
      cross_binfmt_name=qemu-aarch64
      ;;
    *)
      echo "unknown architecture '${1:-}': the one there is is arm64" >&2
      exit 2
      ;;
  esac
  # The sysroot outlives build folders and clones: it is made once per package list.
  cross_cache=${SEXTANT_CROSS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sextant}
  cross_sysroot=$cross_cache/sysroot-$cross_arch
  cross_build=${SEXTANT_CROSS_BUILD:-$cross_root/build/$cross_arch}
  cross_packages=$cross_root/scripts/packages-$cross_arch.txt
}

# The sysroot's identity: its package list and the recipe of scripts/cross-build's
# make_sysroot (bump the recipe when that changes, so that cached sysroots are made again).
cross_sysroot_recipe=1
cross_sysroot_key() {
  echo "recipe $cross_sysroot_recipe $(sha256sum < "$cross_packages")" | sha256sum | cut -c1-16
}

cross_sysroot_ready() {
  [[ -f "$cross_sysroot/.sextant-sysroot" &&
     "$(cat "$cross_sysroot/.sextant-sysroot")" == "$(cross_sysroot_key)" ]]
}

# cross_binfmt [--fresh]: --fresh registers again even when an entry exists (its interpreter is
# opened at registration, flag F: an upgraded qemu is only used once registered again).
cross_binfmt() {
  local entry=/proc/sys/fs/binfmt_misc/$cross_binfmt_name
  if [[ "${1:-}" == --fresh && -f "$entry" && $(id -u) -eq 0 ]]; then
    echo -1 > "$entry" 2> /dev/null || true
  fi
  if [[ -f "$entry" ]] && grep -q '^enabled' "$entry"; then return 0; fi
  [[ $(id -u) -eq 0 ]] || return 1
  if [[ ! -f /proc/sys/fs/binfmt_misc/register ]]; then
    mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc 2> /dev/null || return 1
  fi
  local conf=/usr/lib/binfmt.d/$cross_binfmt_name.conf
  [[ -f "$conf" ]] || return 1
  if [[ -f "$entry" ]]; then
    echo 1 > "$entry" 2> /dev/null || return 1
  else
    cat "$conf" > /proc/sys/fs/binfmt_misc/register 2> /dev/null || return 1
  fi
  [[ -f "$entry" ]] && grep -q '^enabled' "$entry"
}

# qemu-user 8 or later: Debian 12's own 7.2 refuses setsockopt(IP_MULTICAST_IF) with
# ENOPROTOOPT (qemu issue 1837), so Fast DDS and Cyclone DDS never discover each other under it
# (docs/arm64.md). bookworm-backports has a newer qemu-user-static, taken from the same Debian
# archive as the host's sources, through a private apt list (the host's sources stay as they
# are).
cross_qemu_ready() {
  local version
  version=$("$cross_qemu" --version 2> /dev/null | sed -n '1s/.*version \([0-9]*\)\..*/\1/p')
  if [[ -n "$version" ]] && ((version >= 8)); then return 0; fi
  if [[ $(id -u) -ne 0 ]]; then
    echo "cross: $cross_qemu ${version:-missing} is older than 8; as root, scripts/cross-build" \
      "installs qemu-user-static from bookworm-backports" >&2
    return 1
  fi
  local uri
  uri=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources 2> /dev/null)
  [[ -n "$uri" ]] || uri=$(awk '$1 == "deb" && $3 == "bookworm" {print $2; exit}' /etc/apt/sources.list)
  [[ -n "$uri" ]] || { echo "cross: no Debian apt source to take bookworm-backports from" >&2; return 1; }
  local apt_dir=$cross_cache/apt-backports
  mkdir -p "$apt_dir/lists/partial"
  echo "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $uri bookworm-backports main" \
    > "$apt_dir/backports.list"
  local options=(-o Dir::Etc::sourcelist="$apt_dir/backports.list" -o Dir::State::Lists="$apt_dir/lists")
  echo "cross: installing qemu-user-static from bookworm-backports (Debian 12's $version is too old)"
  apt-get "${options[@]}" update -qq &&
    DEBIAN_FRONTEND=noninteractive apt-get "${options[@]}" install -y -qq --no-install-recommends \
      qemu-user-static/bookworm-backports > /dev/null
}
