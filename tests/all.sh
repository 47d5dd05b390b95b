#!/usr/bin/env bash
# The test command of corrmon: `bash tests/all.sh` from anywhere in the repository.
#
# Works on a fresh Debian bookworm machine with the Rust toolchain, as root: installs what is
# missing (Debian's ROS 2 IDL tools, iproute2 and chromium through apt; a venv at .venv with
# tests/requirements.txt), then runs, in one cargo profile (release):
#   cargo fmt --check; cargo clippy --release --all-targets -D warnings; cargo test --release;
#   pytest tests/python.
# Every check step runs even when an earlier one failed; the exit status is non-zero if any
# failed. Idempotent; with everything installed the set-up steps take about a second.
#
# Environment:
#   CORRMON_RUN_MCAP          run.mcap of a `corrmon replay` for tests/python/test_readers.py;
#                             when unset, this script makes one if the replay inputs exist.
#   CORRMON_REPLAY_BAG        input bag for that replay    (default bags/demo.mcap)
#   CORRMON_REPLAY_LINE       line description for it      (default bags/demo_line.yaml)
#   CORRMON_REQUIRE_RUN_MCAP  1: fail when no run.mcap can be had (instead of the reader test
#                             being reported as skipped)
#   CORRMON_REQUIRE_CHROMIUM  1 (set here): the report's browser test fails without chromium
#   CORRMON_REQUIRE_POSTGRES  1 (set here): the feed's PostgreSQL tests fail instead of skipping
#                             when no server binary is installed (Debian's postgresql package;
#                             the tests start a throwaway cluster of their own on 127.0.0.1)
set -euo pipefail
export CORRMON_REQUIRE_CHROMIUM=${CORRMON_REQUIRE_CHROMIUM:-1}
export CORRMON_REQUIRE_POSTGRES=${CORRMON_REQUIRE_POSTGRES:-1}

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
SYS_PYTHON=/usr/bin/python3
APT_PACKAGES=(python3-rosidl rosidl-tools python3-empy python3-catkin-pkg python3-venv iproute2 util-linux chromium postgresql python3-yaml)
STEPS_TOTAL=7
step_no=0
failed=()
passed=()

header() {
    step_no=$((step_no + 1))
    printf '\n==> [%d/%d] %s\n' "$step_no" "$STEPS_TOTAL" "$1"
}

# Runs a check step; records the result and goes on.
check() {
    local name=$1
    shift
    header "$name"
    local t0=$SECONDS
    if "$@"; then
        passed+=("$name")
        printf -- '--- ok: %s (%ds)\n' "$name" $((SECONDS - t0))
    else
        failed+=("$name")
        printf -- '--- FAILED: %s (%ds)\n' "$name" $((SECONDS - t0))
    fi
}

die() {
    printf 'all.sh: %s\n' "$*" >&2
    exit 1
}

# ---------------------------------------------------------------- set-up (fatal on failure)

header "system packages (${APT_PACKAGES[*]})"
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$pkg")
    fi
done
if ((${#missing[@]})); then
    echo "installing: ${missing[*]}"
    [ "$(id -u)" -eq 0 ] || die "need root to apt-get install ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || die "apt-get update failed"
    apt-get install -y -qq --no-install-recommends "${missing[@]}" || die "apt-get install ${missing[*]} failed"
else
    echo "all installed"
fi

header "python venv (.venv, $SYS_PYTHON with system site-packages)"
[ -x "$SYS_PYTHON" ] || die "$SYS_PYTHON missing (Debian's python3)"
venv_ok() {
    [ -x "$VENV/bin/python" ] &&
        grep -q '^include-system-site-packages = true' "$VENV/pyvenv.cfg" 2>/dev/null &&
        [ "$("$VENV/bin/python" -c 'import sys; print(sys.base_prefix)' 2>/dev/null)" = "$("$SYS_PYTHON" -c 'import sys; print(sys.base_prefix)')" ]
}
if ! venv_ok; then
    echo "creating $VENV"
    rm -rf "$VENV"
    "$SYS_PYTHON" -m venv --system-site-packages "$VENV" || die "cannot create venv $VENV"
fi
req_hash=$(sha256sum tests/requirements.txt | cut -d' ' -f1)
stamp="$VENV/.requirements.sha256"
if [ "$(cat "$stamp" 2>/dev/null)" != "$req_hash" ]; then
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q -r tests/requirements.txt ||
        die "pip install -r tests/requirements.txt failed"
    echo "$req_hash" >"$stamp"
else
    echo "requirements up to date"
fi
"$VENV/bin/python" -c 'import rosidl_adapter.parser, rosidl_parser.parser, em, catkin_pkg, rosbags, mcap_ros2, numpy, scipy, pytest, cyclonedds, websocket, schemathesis' ||
    die "the venv cannot import the test dependencies"
echo "$("$VENV/bin/python" --version), $(command -v rosidl || echo 'rosidl: missing')"

# ---------------------------------------------------------------- checks

check "cargo fmt --check" cargo fmt --check
check "cargo clippy --release --all-targets -- -D warnings" cargo clippy --release --all-targets -- -D warnings
check "cargo test --release" cargo test --release

replay_mcap() {
    if [ -n "${CORRMON_RUN_MCAP:-}" ]; then
        [ -s "$CORRMON_RUN_MCAP" ] || { echo "CORRMON_RUN_MCAP=$CORRMON_RUN_MCAP: no such file"; return 1; }
        echo "using CORRMON_RUN_MCAP=$CORRMON_RUN_MCAP"
        return 0
    fi
    local bag=${CORRMON_REPLAY_BAG:-bags/demo.mcap}
    local line=${CORRMON_REPLAY_LINE:-bags/demo_line.yaml}
    if [ -f "$bag" ] && [ -f "$line" ]; then
        local out="$ROOT/out/all-sh-replay"
        rm -rf "$out"
        # The README's main job with FE mode matching on the coarse mesh (CI time: about
        # 80 s for the demo's five models on 2 cores, the default mesh takes 4 min) and a
        # fresh cache, so the tables are computed, not read.
        rm -rf "$ROOT/out/all-sh-fe-cache"
        cargo run --release --quiet --bin corrmon -- replay "$bag" --line "$line" --out "$out" \
            --mesh coarse --cache "$ROOT/out/all-sh-fe-cache" || return 1
        [ -s "$out/run.mcap" ] || { echo "corrmon replay wrote no $out/run.mcap"; return 1; }
        export CORRMON_RUN_MCAP="$out/run.mcap"
        echo "CORRMON_RUN_MCAP=$CORRMON_RUN_MCAP"
        if [ "$bag" = bags/demo.mcap ]; then
            export CORRMON_DEMO_OUT="$out"
            echo "CORRMON_DEMO_OUT=$CORRMON_DEMO_OUT (tests/python/test_demo_modes.py)"
        fi
    elif [ "${CORRMON_REQUIRE_RUN_MCAP:-1}" = 1 ]; then
        echo "no replay inputs ($bag, $line) and CORRMON_REQUIRE_RUN_MCAP=1"
        return 1
    else
        echo "NOTE: no replay inputs ($bag, $line): CORRMON_RUN_MCAP stays unset and"
        echo "      test_readers.py::test_run_mcap_of_corrmon_replay reports SKIPPED"
    fi
}
check "corrmon replay -> run.mcap for the reader test" replay_mcap

run_pytest() {
    local rc=0
    "$VENV/bin/python" -m pytest tests/python || rc=$?
    if [ "$rc" -eq 5 ]; then
        echo "pytest collected no tests (exit 5): counted as a failure"
    fi
    return "$rc"
}
check "pytest tests/python" run_pytest

printf '\n==> summary: %d step(s) ok' "${#passed[@]}"
if ((${#failed[@]})); then
    printf ', %d FAILED:' "${#failed[@]}"
    printf ' [%s]' "${failed[@]}"
    printf '\n'
    exit 1
fi
printf ', none failed\n'
