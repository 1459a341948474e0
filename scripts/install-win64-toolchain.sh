#!/usr/bin/env bash
# Installs the toolchain that builds the win64 FMU binary (x86_64-pc-windows-gnu) and prints the
# directory it lives in. Idempotent: a second run only checks and prints.
#
# - The linker and the mingw runtime: Debian's gcc-mingw-w64-x86-64 (apt-get, as root).
# - rustc and cargo able to build std from source: rustup cannot download a Windows std here, so
#   Debian's rustc-web/cargo-web (whatever version Debian ships now: a stable update, not pinned)
#   with their std, LLVM and std's sources, unpacked with `dpkg-deb -x` into a cache folder
#   outside the clone, keyed by that version (rustc-web conflicts with Debian's rustc, so it is not
#   installed as a package). std itself is then built by cargo -Zbuild-std (scripts/build-fmu-library.sh).
#
# Usage: scripts/install-win64-toolchain.sh [--with-wine]   (prints the toolchain directory on stdout)
#   --with-wine: also Debian's wine64, which the tests run the Windows binaries with.
set -euo pipefail

CACHE="${PENDULUM_FMU_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/pendulum-fmu}"
say() { printf '%s\n' "$*" >&2; }
fail() { say "error: $*"; exit 1; }

apt_install() {
    # $@: Debian packages needed on the machine itself (not unpacked into the cache).
    local missing=()
    for pkg in "$@"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
    done
    [[ ${#missing[@]} -eq 0 ]] && return 0
    [[ $(id -u) -eq 0 ]] || fail "the win64 build needs the Debian packages ${missing[*]}: run \`sudo apt-get install ${missing[*]}\` (or run this script as root)"
    say "installing ${missing[*]} (apt-get)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 ||
        { apt-get update -q >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >&2; }
}

refresh_stale_lists() {
    # rustc-web is a stable/security update: as root, refresh package lists older than a day.
    [[ $(id -u) -eq 0 ]] || return 0
    if [[ -z $(find /var/lib/apt/lists -maxdepth 1 -name '*Packages*' -mmin -1440 2>/dev/null | head -n1) ]]; then
        say "refreshing the apt package lists (apt-get update)"
        apt-get update -q >&2
    fi
}

command -v apt-get >/dev/null || fail "the win64 build needs Debian's apt-get (gcc-mingw-w64-x86-64, rustc-web): this is not a Debian-based machine"
refresh_stale_lists
# The linker, and the shared libraries cargo-web links against.
apt_install gcc-mingw-w64-x86-64 libgit2-1.5 libcurl4 libssh2-1
[[ "${1:-}" == "--with-wine" ]] && apt_install wine64

candidate() { apt-cache policy "$1" 2>/dev/null | sed -n 's/^ *Candidate: //p'; }
VERSION=$(candidate rustc-web)
if [[ -z "$VERSION" || "$VERSION" == "(none)" ]]; then
    [[ $(id -u) -eq 0 ]] && apt-get update -q >&2
    VERSION=$(candidate rustc-web)
fi
[[ -n "$VERSION" && "$VERSION" != "(none)" ]] || fail "apt knows no package rustc-web (Debian 12 bookworm-security ships it): cannot build win64"
DIR="$CACHE/rust-web-$VERSION"
if [[ -f "$DIR/.complete" ]]; then
    printf '%s\n' "$DIR"
    exit 0
fi

# The std and LLVM packages rustc-web names (e.g. libstd-rust-web-1.96, libllvm22).
STD_PKG=$(apt-cache depends rustc-web libstd-rust-web-dev 2>/dev/null | sed -n 's/^ *Depends: \(libstd-rust-web-[0-9.]*\)$/\1/p' | head -n1)
[[ -n "$STD_PKG" ]] || fail "cannot find the std package of rustc-web $VERSION"
LLVM_PKG=$(apt-cache depends "$STD_PKG" | sed -n 's/^ *Depends: \(libllvm[0-9]*\)$/\1/p' | head -n1)
[[ -n "$LLVM_PKG" ]] || fail "cannot find the LLVM package of $STD_PKG"

say "unpacking rustc-web $VERSION ($STD_PKG, $LLVM_PKG, rust-web-src) into $DIR"
rm -rf "$DIR.partial.$$" "$DIR" # "$DIR" without .complete: an interrupted install
mkdir -p "$DIR.partial.$$/debs"
(cd "$DIR.partial.$$/debs" && apt-get download -q rustc-web cargo-web libstd-rust-web-dev "$STD_PKG" "$LLVM_PKG" rust-web-src >&2)
for deb in "$DIR.partial.$$"/debs/*.deb; do
    dpkg-deb -x "$deb" "$DIR.partial.$$/root"
done
rm -rf "$DIR.partial.$$/debs"
touch "$DIR.partial.$$/.complete"
# Another process may have finished first: keep its copy.
mv -T "$DIR.partial.$$" "$DIR" 2>/dev/null || rm -rf "$DIR.partial.$$" "$DIR" # "$DIR" without .complete: an interrupted install
printf '%s\n' "$DIR"
