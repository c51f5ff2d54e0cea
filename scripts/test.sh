#!/usr/bin/env bash
# Run every test of the project on a fresh machine: formatting and lints, the Rust unit,
# integration and system tests, and the Python interoperability suite (fmpy, libcosim,
# pythonfmu) against the packed FMUs. Installs what it needs: xmllint, valgrind, gcc and
# rsvg-convert and libtbb12 (for ecos) from Debian if missing, and a venv in .venv with the pinned FMI tools.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=""
command -v xmllint >/dev/null || missing="$missing libxml2-utils"
command -v valgrind >/dev/null || missing="$missing valgrind"
command -v gcc >/dev/null || missing="$missing gcc"
command -v rsvg-convert >/dev/null || missing="$missing librsvg2-bin"
# ecos (ecospy) links Intel TBB.
ldconfig -p 2>/dev/null | grep -q libtbb.so.12 || missing="$missing libtbb12"
if [ -n "$missing" ]; then
  echo "== installing$missing"
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq $missing >/dev/null
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import fmpy, libcosimpy, pythonfmu, pythonfmu3, ecospy, pytest, scipy, SALib" 2>/dev/null || [ ! -x .venv/bin/cmake ]; then
  echo "== creating .venv with the FMI tools"
  "$PY" -m venv .venv
  .venv/bin/pip install -q --disable-pip-version-check -r tests/python/requirements.txt
fi

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --quiet --release --workspace --all-targets -- -D warnings
echo "== cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --quiet --no-deps --workspace
echo "== cargo xtask pack"
cargo xtask pack
echo "== the Reference FMUs, FMI 2.0 and 3.0 (third-party/Reference-FMUs)"
bash scripts/reference-fmus.sh
echo "== cargo test"
# The master's tests build pythonfmu FMUs with this venv (and fail under CI without it).
export COSIM_VENV="$PWD/.venv"
# Release: the physics oracles integrate tens of simulated seconds.
cargo test --quiet --release --workspace
echo "== Slurm job array on a one-node loopback Slurm (installs slurm-wlm and munge if missing)"
timeout -k 20 180 bash scripts/slurm-test.sh
echo "== python interoperability suite"
export FMU_DIR="$PWD/target/fmu"
(cd tests/python && ../../.venv/bin/python -m pytest -q -p no:cacheprovider)
