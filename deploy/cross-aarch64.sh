#!/usr/bin/env bash
# Builds the six binaries for the OBC's CPU (aarch64-unknown-linux-gnu) with Debian's Rust,
# runs a lockstep `aods run` of them under qemu-user, and compares its summary with the x86_64
# run of the same seed. Prints one JSON object: both summaries' statistics and the largest
# relative difference of any of them.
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
TARGET=aarch64-unknown-linux-gnu
CROSS_DIR=target/cross
OUT=${OUT:-target/cross/compare}
QEMU="qemu-aarch64-static -L /usr/aarch64-linux-gnu"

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
./target/release/aods run --duration-orbits "$ORBITS" --seed "$SEED" --json \
    --domain crossx86$$ > "$OUT/x86_64.json"
AODS_SERVICE_WRAPPER="$QEMU" $QEMU $CROSS_DIR/$TARGET/release/aods run \
    --duration-orbits "$ORBITS" --seed "$SEED" --json --domain crossarm$$ > "$OUT/aarch64.json"
ran=$(date +%s)

python3 - "$OUT/x86_64.json" "$OUT/aarch64.json" $((built - started)) $((ran - built)) <<'EOF'
import json, sys

def stats(summary, prefix=""):
    """Every numeric statistic of a summary, flattened (wall times and pids left out)."""
    out = {}
    for key, value in summary.items():
        name = prefix + key
        if key in ("wall_s", "domain", "processes", "latency_us", "health"):
            continue
        if isinstance(value, dict):
            out.update(stats(value, name + "."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[name] = float(value)
    return out

x86 = json.load(open(sys.argv[1]))
arm = json.load(open(sys.argv[2]))
sx, sa = stats(x86), stats(arm)
worst, worst_key, differing = 0.0, None, 0
for key in sorted(set(sx) & set(sa)):
    a, b = sx[key], sa[key]
    if a != b:
        differing += 1
    rel = abs(a - b) / max(abs(a), abs(b)) if a != b else 0.0
    if rel > worst:
        worst, worst_key = rel, key
print(json.dumps({
    "x86_64": x86, "aarch64": arm,
    "statistics_compared": len(set(sx) & set(sa)),
    "statistics_differing": differing,
    "largest_relative_difference": worst,
    "largest_relative_difference_in": worst_key,
    "cross_build_s": int(sys.argv[3]),
    "runs_s": int(sys.argv[4]),
}))
EOF
