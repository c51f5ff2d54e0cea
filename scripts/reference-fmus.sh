#!/usr/bin/env bash
# Build the Modelica Association's Reference FMUs (third-party/Reference-FMUs, 2-Clause BSD) as
# FMI 2.0 and FMI 3.0 sets into target/reference-fmus/{2,3}/fmus/*.fmu, with cmake from .venv
# (tests/python/requirements.txt) and the system's gcc. The interoperability suite runs them
# under cosim and under fmpy (tests/python/test_reference_fmus.py).
set -euo pipefail
cd "$(dirname "$0")/.."
CMAKE="${CMAKE:-.venv/bin/cmake}"
[ -x "$CMAKE" ] || CMAKE=cmake
for v in 2 3; do
  out="target/reference-fmus/$v"
  # The default build type: Release turns a warning in Resource/model.c into an error (-Werror).
  "$CMAKE" -S third-party/Reference-FMUs -B "$out" -D FMI_VERSION=$v >/dev/null
  "$CMAKE" --build "$out" -j 2 >/dev/null
  echo "$out/fmus: $(ls "$out/fmus" | tr '\n' ' ')"
done
