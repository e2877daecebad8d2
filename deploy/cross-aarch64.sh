#!/usr/bin/env bash
# Builds the six binaries for the OBC's CPU (aarch64-unknown-linux-gnu) with Debian's Rust,
# runs the in-process engine (`aods sim`) and a lockstep `aods run` of them under qemu-user, and
# compares their summaries with the x86_64 runs of the same seed (deploy/compare-summaries.py).
# Prints one JSON object: both summaries and the largest relative difference of any statistic.
#
#   deploy/cross-aarch64.sh                 # installs the Debian packages if missing
#   ORBITS=0.2 SEED=5 deploy/cross-aarch64.sh
#
# Needs (installed here when missing, as root): after `dpkg --add-architecture arm64`, the
# packages rustc-web and cargo-web (Rust 1.96 as /usr/bin/rustc and /usr/bin/cargo, beside the
# rustup toolchain), libstd-rust-web-dev:arm64, gcc-aarch64-linux-gnu, libc6-dev:arm64 and
# qemu-user-static. The services are started through `AODS_SERVICE_WRAPPER` (qemu-aarch64-static
# runs each one in its own process), so no binfmt_misc registration is needed.
set -euo pipefail
cd "$(dirname "$0")/.."
ORBITS=${ORBITS:-0.2}
SEED=${SEED:-5}
# Statistics from 300 s: the default 1800 s would leave none in 0.2 orbits (1160 s).
CONVERGENCE_S=${CONVERGENCE_S:-300}
TARGET=aarch64-unknown-linux-gnu
CROSS_DIR=target/cross
OUT=${OUT:-target/cross/compare}
# One glibc: `-L` maps the interpreter to the cross ld.so (libc6-arm64-cross), but not the
# host's /etc/ld.so.cache, which names the multiarch libc6:arm64 in /lib/aarch64-linux-gnu.
# Loaded together, two builds of glibc 2.36 (2.36-8 and 2.36-9+deb12u15 here) disagree on the
# private `_rtld_global` (4512 and 4520 bytes): the newer libc's pthread_create walks a wrong
# stack-cache list head forever, and the emulated `aods run` spun there before its watcher
# thread started. LD_LIBRARY_PATH (searched before the cache) keeps ld.so, libc, libm and
# libgcc_s the cross packages', those the binaries were linked against; the services inherit it.
QEMU="qemu-aarch64-static -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=/usr/aarch64-linux-gnu/lib"

if ! [ -x /usr/bin/cargo ] || ! [ -d /usr/lib/rustlib/$TARGET ] || ! command -v qemu-aarch64-static > /dev/null; then
    dpkg --add-architecture arm64
    apt-get update -qq
    apt-get install -y -qq rustc-web cargo-web libstd-rust-web-dev:arm64 gcc-aarch64-linux-gnu \
        libc6-dev:arm64 qemu-user-static
fi

started=$(date +%s)
# Debian's cargo with Debian's rustc (the rustup proxies first in PATH have no aarch64 std).
RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc \
CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc \
    /usr/bin/cargo build --release --locked --workspace --bins --target $TARGET \
    --target-dir $CROSS_DIR
built=$(date +%s)
file $CROSS_DIR/$TARGET/release/aods | grep -q "ARM aarch64" || { echo "not an aarch64 binary" >&2; exit 1; }

# The x86_64 reference, with the machine's own toolchain.
cargo build --release --locked --workspace --bins
mkdir -p "$OUT"
ARM=$CROSS_DIR/$TARGET/release
# 1. The in-process engine (every stage in one process): the numerical agreement.
./target/release/aods sim --duration-orbits "$ORBITS" --seed "$SEED" --convergence-s "$CONVERGENCE_S" --json > "$OUT/sim_x86_64.json"
$QEMU $ARM/aods sim --duration-orbits "$ORBITS" --seed "$SEED" --convergence-s "$CONVERGENCE_S" --json > "$OUT/sim_aarch64.json"
# 2. The five processes over iceoryx2 in lockstep, every service under qemu-user.
./target/release/aods run --duration-orbits "$ORBITS" --seed "$SEED" --convergence-s "$CONVERGENCE_S" --json \
    --domain crossx86$$ > "$OUT/run_x86_64.json"
bus_ok=0
if AODS_SERVICE_WRAPPER="$QEMU" timeout 600 $QEMU $ARM/aods run --duration-orbits "$ORBITS" \
    --seed "$SEED" --convergence-s "$CONVERGENCE_S" --json --domain crossarm$$ > "$OUT/run_aarch64.json" 2> "$OUT/run_aarch64.log"; then
    bus_ok=1
fi
pkill -f "crossarm$$" || true
ran=$(date +%s)

python3 deploy/compare-summaries.py "$OUT" "$bus_ok" $((built - started)) $((ran - built))
