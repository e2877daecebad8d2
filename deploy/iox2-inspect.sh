#!/usr/bin/env bash
# Looks at a live AODS run with iceoryx2's own CLI (iceoryx2-cli 0.10.0, `iox2`).
#
# Starts `aods run --realtime` in a domain of its own, points the CLI at that domain, and runs
# `iox2 service list / details / subscribe / listen / hz` and `iox2 node list / details`
# against it, printing each command and its output. The run ends by itself; the script waits
# for it and checks that nothing of the domain is left in /dev/shm or under iceoryx2's root.
# Exits non-zero if the CLI sees none of our services, or if the run fails.
#
# Usage: deploy/iox2-inspect.sh            (from anywhere; docs/iox2.md explains the output)
# Environment:
#   IOX2_DOMAIN           domain of the run (default iox2demo; 1-32 of [A-Za-z0-9_-])
#   IOX2_DURATION_ORBITS  run length (default 0.1: 580 s simulated, about 58 s at --speed 10)
#   IOX2_SPEED            real-time speed-up of the run (default 10)
#   IOX2_HZ_SECONDS       measurement time of each `iox2 service hz` (default 5)
#   AODS_ICEORYX2_CONFIG  as for the services: their iceoryx2 config file; the CLI gets the
#                         same file with the domain's prefix
# Needs: `cargo install iceoryx2-cli --version =0.10.0 --locked` (iox2 on PATH or in
# ~/.cargo/bin). Builds the six AODS binaries (release) only if one of them is missing.

set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="$ROOT/target/release"
DOMAIN="${IOX2_DOMAIN:-iox2demo}"
ORBITS="${IOX2_DURATION_ORBITS:-0.1}"
SPEED="${IOX2_SPEED:-10}"
HZ_S="${IOX2_HZ_SECONDS:-5}"
PREFIX="aods_${DOMAIN}_"
BINARIES=(aods aods-sim aods-sensor-acquisition aods-prefilter aods-attitude-ukf aods-orbit-ukf)

export PATH="$PATH:${CARGO_HOME:-$HOME/.cargo}/bin"
if ! command -v iox2 >/dev/null || ! command -v iox2-service >/dev/null; then
    echo "iox2-inspect: iox2 not found; install it with" >&2
    echo "  cargo install iceoryx2-cli --version =0.10.0 --locked" >&2
    exit 2
fi

missing=()
for b in "${BINARIES[@]}"; do [[ -x "$BIN/$b" ]] || missing+=("$b"); done
if ((${#missing[@]})); then
    echo "iox2-inspect: building ${missing[*]} (release)" >&2
    pkgs=()
    for b in "${BINARIES[@]}"; do pkgs+=(-p "$b"); done
    (cd "$ROOT" && cargo build --release --locked "${pkgs[@]}")
fi

# The CLI has no flag and no environment variable for its configuration: iceoryx2's
# Config::global_config() loads the first of ./config/iceoryx2.toml (relative to the working
# directory), ~/.config/iceoryx2/iceoryx2.toml and /etc/iceoryx2/iceoryx2.toml, else the
# defaults (prefix "iox2_"). Our services use Domain::config (services/bus/src/node.rs): the
# file named by AODS_ICEORYX2_CONFIG or the defaults, with global.prefix = "aods_<domain>_".
# So the CLI runs in a scratch directory holding config/iceoryx2.toml = that same config.
WORK="$(mktemp -d "${TMPDIR:-/tmp}/iox2-inspect.XXXXXX")"
mkdir -p "$WORK/config"
if [[ -n "${AODS_ICEORYX2_CONFIG:-}" ]]; then
    # The services' file, with global.prefix replaced (or added) as Domain::config does.
    awk -v prefix="$PREFIX" '
        function put() { printf "prefix = \"%s\"\n", prefix; done = 1 }
        /^[ \t]*\[/ {
            if (section == "global" && !done) put()
            section = $0; gsub(/[][ \t]/, "", section); print; next
        }
        section == "global" && /^[ \t]*prefix[ \t]*=/ { put(); next }
        { print }
        END { if (!done) { if (section != "global") print "[global]"; put() } }
    ' "$AODS_ICEORYX2_CONFIG" >"$WORK/config/iceoryx2.toml"
else
    printf '[global]\nprefix = "%s"\n' "$PREFIX" >"$WORK/config/iceoryx2.toml"
fi

RUN_PID=""
cleanup() {
    # Only on an early exit: stop the run we started (it shuts its services down and cleans
    # its domain on SIGTERM) and wait for it.
    if [[ -n "$RUN_PID" ]] && kill -0 "$RUN_PID" 2>/dev/null; then
        kill -TERM "$RUN_PID" 2>/dev/null || true
        wait "$RUN_PID" 2>/dev/null || true
    fi
    rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Runs one CLI command in the scratch directory (so it loads config/iceoryx2.toml), bounded
# by a timeout: a CLI node still alive when the run ends would make `aods run` refuse to
# retire its domain.
cli() {
    local limit="$1"
    shift
    printf '\n$ %s\n' "$*"
    local rc=0
    (cd "$WORK" && timeout "$limit" "$@") || rc=$?
    [[ $rc -eq 0 ]] || printf '[exit status %s]\n' "$rc"
    return 0
}

echo "iox2-inspect: $(iox2 --version), domain $DOMAIN (iceoryx2 prefix $PREFIX)"
echo "iox2-inspect: CLI config $WORK/config/iceoryx2.toml:"
sed 's/^/    /' "$WORK/config/iceoryx2.toml"

RUN_LOG="$WORK/run.stderr"
printf '\n$ %s\n' "aods run --realtime --speed $SPEED --duration-orbits $ORBITS --convergence-s 0 --domain $DOMAIN &"
"$BIN/aods" run --realtime --speed "$SPEED" --duration-orbits "$ORBITS" --convergence-s 0 \
    --domain "$DOMAIN" >"$WORK/run.stdout" 2>"$RUN_LOG" &
RUN_PID=$!

# Running = the supervisor has started every service and the attitude filter's topic exists.
for _ in $(seq 1 300); do
    kill -0 "$RUN_PID" 2>/dev/null || break
    if grep -q "^aods run: domain $DOMAIN" "$RUN_LOG" 2>/dev/null &&
        (cd "$WORK" && iox2 service list 2>/dev/null) | grep -q '"aods/v1/attitude_estimate"'; then
        break
    fi
    sleep 0.1
done
if ! kill -0 "$RUN_PID" 2>/dev/null; then
    echo "iox2-inspect: aods run ended before it was seen running:" >&2
    tr '\r' '\n' <"$RUN_LOG" >&2
    exit 1
fi
tr '\r' '\n' <"$RUN_LOG" | grep -v '%' || true

# The CLI with its default configuration (prefix "iox2_") sees none of our services: the
# domain's prefix starts the name of every file of the domain.
printf '\n# the same command from a directory without config/ (iceoryx2 defaults, prefix "iox2_"):\n$ iox2 service list\n'
(cd / && timeout 10 iox2 service list 2>&1) || true

cli 10 iox2 config show current
cli 10 iox2 service list
SEEN=$( (cd "$WORK" && timeout 10 iox2 service list 2>/dev/null) | grep -c '"aods/v1/' || true)
cli 10 iox2 service details aods/v1/attitude_estimate
cli 10 iox2 service details aods/v1/attitude_estimate/event
cli 10 iox2 node list
cli 10 iox2 node details aods-attitude-ukf
cli 10 iox2 service subscribe --max-messages 2 aods/v1/attitude_estimate
cli 10 iox2 service subscribe --max-messages 1 --format JSON aods/v1/health
cli 10 iox2 service listen --timeout-in-ms 2000 --repetitions 2 aods/v1/attitude_estimate/event
for topic in attitude_estimate sensor_frame orbit_estimate health lockstep/step_done; do
    cli $((HZ_S + 5)) iox2 service hz --timeout "$HZ_S" --format JSON "aods/v1/$topic"
done
# hz on an event service (or a name that does not exist) waits for a publish-subscribe service
# of that name until its timeout, then exits 0 without printing anything.
cli 10 iox2 service hz --timeout 2 aods/v1/attitude_estimate/event

if ! kill -0 "$RUN_PID" 2>/dev/null; then
    echo "iox2-inspect: warning: the run ended while the CLI was still looking" >&2
fi
echo
echo "iox2-inspect: waiting for the run to end by itself"
RUN_RC=0
wait "$RUN_PID" || RUN_RC=$?
RUN_PID=""
cat "$WORK/run.stdout"
echo "iox2-inspect: aods run exited with status $RUN_RC"

# Nothing of the domain left behind: /dev/shm and iceoryx2's root directory.
ROOT_PATH=$( (cd "$WORK" && iox2 config show current) | sed -n 's/^root-path = "\(.*\)"$/\1/p' | head -n1)
LEFT=$( { ls /dev/shm; [[ -d "$ROOT_PATH" ]] && find "$ROOT_PATH"; } 2>/dev/null | grep -c "$PREFIX" || true)
echo "iox2-inspect: files of prefix $PREFIX left in /dev/shm and $ROOT_PATH: $LEFT"

STATUS=0
if [[ "$SEEN" -eq 0 ]]; then
    echo "iox2-inspect: FAIL: iox2 service list showed none of our aods/v1/ services" >&2
    STATUS=1
else
    echo "iox2-inspect: iox2 service list showed $SEEN aods/v1/ services"
fi
[[ "$RUN_RC" -eq 0 ]] || STATUS=1
[[ "$LEFT" -eq 0 ]] || STATUS=1
exit "$STATUS"
