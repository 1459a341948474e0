#!/usr/bin/env bash
# Valgrind memcheck over (1) the native Rust driver of tests/memcheck_driver.rs (full runs, FMU
# states, hostile input: any error or definite leak fails) and (2) an fmpy-driven run (judged on
# the reports that involve our library; CPython's own are not ours to fix). Needs the release
# build and target/fmu from tests/run.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
command -v valgrind >/dev/null || { echo "error: valgrind is required (apt-get install valgrind)" >&2; exit 1; }
driver=$(cargo test --release -p pendulum-fmu --test memcheck_driver --no-run 2>&1 | sed -n 's/.*(\(target\/release\/deps\/memcheck_driver-[0-9a-f]*\)).*/\1/p' | tail -1)
[[ -x "$driver" ]] || { echo "error: memcheck driver not found" >&2; exit 1; }
echo "native driver: $driver"
valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite --show-leak-kinds=definite \
    -q "$driver" --test-threads=1
log=target/valgrind-fmpy.log
PYTHONMALLOC=malloc valgrind --leak-check=full --show-leak-kinds=definite --num-callers=40 \
    --log-file="$log" .venv/bin/python tests/valgrind/fmpy_run.py
.venv/bin/python tests/valgrind/check_log.py "$log"
