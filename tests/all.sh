#!/usr/bin/env bash
# The test command of corrmon: `bash tests/all.sh` from anywhere in the repository.
#
# Works on a fresh Debian bookworm machine with the Rust toolchain, as root: installs what is
# missing (Debian's ROS 2 IDL tools, iproute2 and chromium through apt; a venv at .venv with
# tests/requirements.txt), then runs, in one cargo profile (release):
#   cargo fmt --check; cargo clippy --release --all-targets -D warnings; cargo test --release;
#   pytest tests/python; the fuzz targets (fuzz/) briefly, where nightly and cargo-fuzz are.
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
#   CORRMON_FUZZ_SECONDS      seconds each fuzz target runs (default 15; 0 skips the step)
#   CORRMON_FUZZ_INSTALL      1: install cargo-fuzz when it is missing (else the step is skipped)
#   CORRMON_FUZZ_TARGET_DIR   the fuzz build's target directory (default
#                             ~/.cache/corrmon/fuzz-target: kept between runs on one machine,
#                             so a run rebuilds only what changed)
set -euo pipefail
export CORRMON_REQUIRE_CHROMIUM=${CORRMON_REQUIRE_CHROMIUM:-1}
export CORRMON_REQUIRE_POSTGRES=${CORRMON_REQUIRE_POSTGRES:-1}

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
SYS_PYTHON=/usr/bin/python3
APT_PACKAGES=(python3-rosidl rosidl-tools python3-empy python3-catkin-pkg python3-venv iproute2 util-linux chromium postgresql python3-yaml)
STEPS_TOTAL=8
step_no=0
failed=()
passed=()
skipped=()
# A check step sets this to a reason to be reported skipped instead of ok.
step_skipped=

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
    step_skipped=
    if "$@"; then
        if [ -n "$step_skipped" ]; then
            skipped+=("$name")
            printf -- '--- skipped: %s (%s)\n' "$name" "$step_skipped"
            return
        fi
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
check "cargo test --release" cargo test --release --no-fail-fast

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

# The fuzz targets (fuzz/, cargo-fuzz), each for a bounded time from seeds made afresh
# (scripts/fuzz_seeds.sh); fails when a target finds a crash, a timeout or an out-of-memory
# input (kept under out/fuzz/artifacts/). Runs where cargo-fuzz is installed (a machine that
# fuzzes keeps its instrumented build in the target directory); skipped without it unless
# CORRMON_FUZZ_INSTALL=1: on a fresh machine installing cargo-fuzz and building every
# dependency with instrumentation takes 20 min (2 cores), which would take CI past 30 min.
run_fuzz() {
    local secs=${CORRMON_FUZZ_SECONDS:-15}
    if [ "$secs" = 0 ]; then
        step_skipped="CORRMON_FUZZ_SECONDS=0"
        return 0
    fi
    if ! rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
        step_skipped="no nightly toolchain in rustup toolchain list"
        return 0
    fi
    if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
        if [ "${CORRMON_FUZZ_INSTALL:-0}" != 1 ]; then
            step_skipped="cargo-fuzz not installed (CORRMON_FUZZ_INSTALL=1 installs it, or cargo install cargo-fuzz --locked)"
            return 0
        fi
        echo "installing cargo-fuzz"
        cargo install cargo-fuzz --locked --quiet || return 1
    fi
    local target_dir=${CORRMON_FUZZ_TARGET_DIR:-$HOME/.cache/corrmon/fuzz-target}
    local out="$ROOT/out/fuzz"
    rm -rf "$out"
    mkdir -p "$out/artifacts"
    bash scripts/fuzz_seeds.sh "$out/corpus" >"$out/seeds.log" 2>&1 || { cat "$out/seeds.log"; return 1; }
    local t0=$SECONDS
    (cd fuzz && cargo +nightly fuzz build -a --target-dir "$target_dir") >"$out/build.log" 2>&1 ||
        { tail -n 30 "$out/build.log"; return 1; }
    echo "built the fuzz targets in $((SECONDS - t0)) s (log: out/fuzz/build.log)"
    local rc=0 t
    for t in $(cd fuzz && cargo +nightly fuzz list); do
        mkdir -p "$out/artifacts/$t"
        if (cd fuzz && cargo +nightly fuzz run -a --target-dir "$target_dir" "$t" "$out/corpus/$t" -- \
            -max_total_time="$secs" -rss_limit_mb=1024 -malloc_limit_mb=512 -timeout=10 \
            -artifact_prefix="$out/artifacts/$t/" -print_final_stats=1) >"$out/$t.log" 2>&1; then
            printf '  %-18s %s\n' "$t" "$(grep -Eo '(cov|ft|corp|exec/s|rss): [^ ]+' "$out/$t.log" | tail -n 5 | tr '\n' ' ')$(grep -Eo 'Done [0-9]+ runs' "$out/$t.log" | tail -n 1)"
        else
            rc=1
            printf '  %-18s FAILED (log out/fuzz/%s.log):\n' "$t" "$t"
            grep -E 'panicked|ERROR: libFuzzer|SUMMARY|Test unit written' "$out/$t.log" | head -n 8 | sed 's/^/    /'
        fi
    done
    return "$rc"
}
check "fuzz targets (cargo +nightly fuzz, ${CORRMON_FUZZ_SECONDS:-15} s each)" run_fuzz

printf '\n==> summary: %d step(s) ok' "${#passed[@]}"
if ((${#skipped[@]})); then
    printf ', %d skipped:' "${#skipped[@]}"
    printf ' [%s]' "${skipped[@]}"
fi
if ((${#failed[@]})); then
    printf ', %d FAILED:' "${#failed[@]}"
    printf ' [%s]' "${failed[@]}"
    printf '\n'
    exit 1
fi
printf ', none failed\n'
