#!/usr/bin/env bash
# Sets bcg up on Debian 12 and runs it:
#   tools/setup.sh --sample   install what is missing, build Release, write the report of samples/synthetic-10min.flac
#   tools/setup.sh --test     install what is missing, build Release, run the whole test suite
#   tools/setup.sh            install and build only
# Idempotent: apt is skipped when every package is present, and the build is incremental.
# BCG_WERROR=ON turns warnings into errors (as CI does).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

mode=${1:-}
case "$mode" in
  ""|--sample|--test) ;;
  *) echo "usage: tools/setup.sh [--sample | --test]" >&2; exit 2 ;;
esac

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libfftw3-dev libsndfile1-dev libsundials-dev libmatio-dev libedf-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev nettle-dev libboost-dev libceres-dev
  libopenmpi-dev openmpi-bin libsqlite3-dev
  slurm-wlm munge
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox chromium chromium-driver libpng-dev
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib python3-pandas python3-venv python3-wheel
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" -eq 0 ]; then
    as_root=()
  elif command -v sudo >/dev/null 2>&1; then
    as_root=(sudo)
  else
    echo "setup: these Debian packages are missing and this user cannot install them: ${missing[*]}" >&2
    exit 1
  fi
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

jobs=$(nproc 2>/dev/null || echo 2)
# The test run leaves the benchmarks out (they time, they do not test, and CI
# has 20 minutes); the other modes build them too.
benchmarks=ON
if [ "$mode" = --test ]; then benchmarks=OFF; fi
cmake --preset release -DBCG_WERROR="${BCG_WERROR:-OFF}" -DBCG_BUILD_BENCHMARKS="$benchmarks" >/dev/null
cmake --build --preset release -j "$jobs"

case "$mode" in
  --sample)
    # The main job: the model-versus-measurement report of the synthetic
    # 10-minute recording (its mass and channel names come from its sidecar).
    sample=samples/synthetic-10min.flac
    out=out/sample
    build/bin/bcg info "$sample"
    echo
    build/bin/bcg report "$sample" --epoch-s 300 --out "$out" --force
    echo
    echo "setup: the report is $root/$out/report.html (the files behind it are beside it)"
    ;;
  --test)
    ctest --preset release -j "$jobs"
    ;;
esac
