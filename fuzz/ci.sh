#!/usr/bin/env bash
# Runs every fuzz target of fuzz/ for N seconds each (first argument, default 20), starting from
# the checked-in seeds (fuzz/seeds/<target>) plus whatever fuzz/corpus/<target> holds from
# earlier runs. Installs cargo-fuzz if it is missing. Works on a stable toolchain: cargo-fuzz
# passes nightly -Z flags, which RUSTC_BOOTSTRAP=1 allows.
#
#   fuzz/ci.sh            # 20 s per target
#   fuzz/ci.sh 300        # 5 min per target
#   FUZZ_SANITIZER=address fuzz/ci.sh 60   # with AddressSanitizer (default: none)
#
# Exit status 0 if no target crashed; otherwise 1, with the crashing inputs in
# fuzz/artifacts/<target>/ (replay one: cargo fuzz run <target> <file>).
set -euo pipefail

secs="${1:-20}"
sanitizer="${FUZZ_SANITIZER:-none}"
cd "$(dirname "$0")"
export RUSTC_BOOTSTRAP=1

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "== installing cargo-fuzz"
    cargo install cargo-fuzz --locked
fi

echo "== building the targets (sanitizer: $sanitizer)"
cargo fuzz build --sanitizer "$sanitizer"

failed=()
summary=()
for target in $(cargo fuzz list); do
    case "$target" in
        tile_apply) max_len=16384 ;;  # a few real 64x64 tiles per input (seeds: up to 8 KiB)
        decode | decode_at) max_len=50000 ;;  # reaches the 48 KiB scan limit
        *) max_len=4096 ;;
    esac
    mkdir -p "corpus/$target"
    dirs=("corpus/$target")
    [ -d "seeds/$target" ] && dirs+=("seeds/$target")
    log="$(mktemp)"
    echo "== $target: ${secs} s"
    if cargo fuzz run --sanitizer "$sanitizer" "$target" "${dirs[@]}" -- \
        -max_total_time="$secs" -max_len="$max_len" -print_final_stats=1 >"$log" 2>&1; then
        status=ok
    else
        status=CRASH
        failed+=("$target")
        grep -E "panicked|ERROR|SUMMARY|Test unit written" "$log" | head -n 20 || true
    fi
    runs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo '?')"
    rate="$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo '?')"
    cov="$(grep -oE 'cov: [0-9]+' "$log" | tail -n 1 || true)"
    summary+=("$(printf '%-12s %-6s %10s runs %8s exec/s  %s' "$target" "$status" "$runs" "$rate" "$cov")")
    rm -f "$log"
done

echo "== summary"
printf '%s\n' "${summary[@]}"
if [ "${#failed[@]}" -ne 0 ]; then
    echo "crashed: ${failed[*]} (inputs in fuzz/artifacts/)"
    exit 1
fi
