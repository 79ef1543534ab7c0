#!/usr/bin/env bash
# Packages tacdiff-abi from this checkout (`cargo package`, which also builds the packaged crate on
# its own) and files the .crate in a cargo local registry at REGISTRY, then prints the
# .cargo/config.toml that makes a plugin project outside the checkout take crates.io dependencies
# from that registry. Extra arguments go to `cargo package` (e.g. --offline, --allow-dirty).
#
#   core/abi/scripts/local-registry.sh ~/tacdiff-registry > ~/my-plugins/.cargo/config.toml
set -euo pipefail
if [[ $# -lt 1 || $1 == -* ]]; then
    echo "usage: $0 REGISTRY [CARGO-PACKAGE-ARGS...]" >&2
    exit 2
fi
registry=$1
shift
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
version="$(sed -n 's/^version = "\(.*\)"$/\1/p' "$root/core/abi/Cargo.toml" | head -n 1)"
[[ -n $version ]] || { echo "error: no version in $root/core/abi/Cargo.toml" >&2; exit 1; }
(cd "$root" && "${CARGO:-cargo}" package -q -p tacdiff-abi "$@") >&2
crate="${CARGO_TARGET_DIR:-$root/target}/package/tacdiff-abi-$version.crate"
[[ -f $crate ]] || { echo "error: cargo package made no $crate" >&2; exit 1; }
mkdir -p "$registry/index/ta/cd"
registry="$(cd "$registry" && pwd)"
cp "$crate" "$registry/"
# The index entry: cargo checks the .crate against this SHA-256 before it builds anything.
sum="$(sha256sum "$registry/tacdiff-abi-$version.crate" | cut -d ' ' -f 1)"
printf '{"name":"tacdiff-abi","vers":"%s","deps":[],"cksum":"%s","features":{},"yanked":false}\n' \
    "$version" "$sum" > "$registry/index/ta/cd/tacdiff-abi"
cat <<TOML
[source.crates-io]
replace-with = "tacdiff-local"

[source.tacdiff-local]
local-registry = "$registry"
TOML
