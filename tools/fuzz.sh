#!/usr/bin/env bash
# Builds the libFuzzer harnesses (the asan preset: clang, ASan + UBSan, in
# build-asan/, the build that also runs the sanitizer test suite) and runs
# each parser's harness from its seeds, two at a time.
#   tools/fuzz.sh                  every harness for 30 s
#   tools/fuzz.sh 3600             every harness for an hour
#   tools/fuzz.sh 600 csv mat      only these, 10 minutes each
#   tools/fuzz.sh install          only install clang and its libFuzzer runtime
# A finding (crash, sanitizer report, leak, out-of-memory, timeout) stops its
# harness and is saved as build-asan/findings/<parser>/<kind>-<hash>; fix the
# parser and add the input to tests/fuzz/regressions/<parser>/, which the
# ordinary test test_fuzz_regressions replays. Inputs that reach new code are
# kept in build-asan/corpus/<parser>/ for the next run (not committed).
# Exits 1 when any harness found something.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

seconds=${1:-30}
shift || true
case "$seconds" in
  install) ;;
  ''|*[!0-9]*) echo "usage: tools/fuzz.sh [SECONDS [PARSER...]] | tools/fuzz.sh install" >&2; exit 2 ;;
esac

# clang and its libFuzzer runtime, from Debian, when missing.
fuzz_packages=(clang libclang-rt-14-dev)
missing=()
for package in "${fuzz_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
  as_root=()
  [ "$(id -u)" -eq 0 ] || as_root=(sudo)
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
[ "$seconds" = install ] && exit 0

[ -f build-asan/CMakeCache.txt ] || cmake --preset asan >/dev/null
cmake --build --preset fuzzers -j "$(nproc 2>/dev/null || echo 2)"

if [ $# -gt 0 ]; then
  parsers=("$@")
else
  parsers=()
  for harness in tests/fuzz/fuzz_*.cpp; do
    name=$(basename "$harness" .cpp)
    parsers+=("${name#fuzz_}")
  done
fi

out=build-asan
mkdir -p "$out/logs"
run_one() {
  local parser=$1 seconds=$2 out=$3
  local dict=()
  [ -f "tests/fuzz/$parser.dict" ] && dict=("-dict=tests/fuzz/$parser.dict")
  mkdir -p "$out/corpus/$parser" "$out/findings/$parser"
  # The first corpus folder receives new inputs; the committed seeds stay as they are.
  if UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1 \
      LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp" \
      "$out/bin/fuzz_$parser" "$out/corpus/$parser" "tests/fuzz/corpus/$parser" "${dict[@]}" \
      -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -malloc_limit_mb=512 -print_final_stats=1 \
      -artifact_prefix="$out/findings/$parser/" >"$out/logs/$parser.log" 2>&1; then
    echo "$parser ok"
  else
    echo "$parser FOUND SOMETHING (see $out/logs/$parser.log and $out/findings/$parser/)"
    return 1
  fi
}
export -f run_one

status=0
printf '%s\n' "${parsers[@]}" | xargs -P 2 -I{} bash -c 'run_one "$@"' _ {} "$seconds" "$out" \
  | tee "$out/logs/results.txt" || status=1

printf '\n%-16s %12s %10s\n' parser executions exec/s
for parser in "${parsers[@]}"; do
  log="$out/logs/$parser.log"
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
  printf '%-16s %12s %10s\n' "$parser" "${runs:--}" "${rate:--}"
done
if [ $status -ne 0 ]; then
  echo "fuzz: findings above; each log ends with the input and the report" >&2
  for parser in "${parsers[@]}"; do
    if ls "$out/findings/$parser"/* >/dev/null 2>&1; then
      echo "--- $parser: $(ls "$out/findings/$parser")" >&2
      grep -m 5 -E "ERROR|SUMMARY|runtime error|Direct leak|out-of-memory|timeout" "$out/logs/$parser.log" >&2 || true
    fi
  done
fi
clean=$(grep -c ' ok$' "$out/logs/results.txt" || true)
echo "fuzz: $clean passed, $((${#parsers[@]} - clean)) failed"
exit $status
