#!/usr/bin/env bash
# Mutation testing with cargo-mutants (issue 16): every mutant of the chosen code must be caught by
# the Rust suite (`cargo test --lib --tests`, doctests and benches left out; the whole workspace's
# tests: a mutant of the FMU runtime may be caught by a test of the tools in tools/tests), or be
# listed in README.md's testing section with the reason it survives. Slow on 2 cores (a build and
# the suite per mutant), so it is not part of .ci/run: run it for the files a change touches.
#
#   tests/mutants.sh src/physics/mod.rs src/physics/rk2.rs    # every mutant of these files
#   tests/mutants.sh --re 'install_panic_hook'                 # mutants whose name matches
#   tests/mutants.sh --shard 0/75 src/physics/                 # one shard of a directory
#   tests/mutants.sh --screen --in-place src/fmi/ffi.rs        # two tiers (below): the fast way
#   tests/mutants.sh --screen=lib,fmi_physics src/physics/lqr.rs
#
# Arguments that are paths become --file (a directory: every .rs file under it); anything else is
# passed to cargo-mutants as it is. The report is in mutants.out/ (outcomes.json, missed.txt,
# caught.txt, unviable.txt, timeout.txt). cargo-mutants is installed if missing (crates.io).
#
# What a mutant costs, and how it is cut (measured 2026-12-17 on the 2 shared cores):
# - Builds use Cargo.toml's `mutants` profile: release's optimisation with incremental compilation
#   and 256 codegen units, so a mutant rebuilds the code it changes, not the crate (the build of a
#   mutant of src/fmi/instance.rs: 109 s with the release profile, 20 s with this one; the suite
#   runs in about 19 s, and a caught mutant usually stops at its first failing test binary).
#   Rust never contracts or reorders floating-point operations, so the numbers are release's.
# - `--screen[=T,...]` runs two tiers. Tier 1 (the screen) tests every mutant against this
#   package's own tests only (`--lib --tests` of pendulum-fmu, or the listed targets: `lib` for
#   the unit tests, a name for tests/NAME.rs): no tools crate, no examples to rebuild (12 s a
#   mutant). Tier 2 re-tests the screen's survivors and timeouts, and only those, against the
#   whole suite (cargo-mutants --iterate skips what tier 1 caught or found unviable). A mutant
#   that a part of the suite catches is caught by the suite, so the record is the full suite's.
#   After it, mutants.out/ holds tier 2's report, with tier 1's beside it as
#   mutants.out/screen-outcomes.json (scripts/mutants_summary.py adds the two up).
# - `--in-place` mutates this tree and builds in its warm target/ (no copy of the tree: commit
#   nothing while it runs; if it is interrupted, `git checkout src/` restores the code).
# - Each tier runs the unmutated tree first (cargo-mutants' baseline: it must pass, and it sets
#   the timeouts); `--baseline skip --timeout 120` saves that when the tree is known to pass.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! cargo mutants --version >/dev/null 2>&1; then
    cargo install cargo-mutants --locked
fi

args=()
screen=""
while (($#)); do
    case "$1" in
        --screen) screen="package" ;;
        --screen=*) screen="${1#--screen=}" ;;
        -*) args+=("$1")
            if [[ $# -gt 1 && "$2" != -* && ! -e "$2" ]]; then args+=("$2"); shift; fi ;;
        *) if [[ -d "$1" ]]; then
               while IFS= read -r f; do args+=(--file "$f"); done < <(find "$1" -name '*.rs' | sort)
           elif [[ -f "$1" ]]; then
               args+=(--file "$1")
           else
               echo "error: $1 is neither a file nor a directory" >&2
               exit 1
           fi ;;
    esac
    shift
done

# Without --in-place, cargo-mutants copies the tree (and its target/) once and tests one mutant
# at a time in the copy.
copy=(--copy-target=true -j 1)
for a in "${args[@]}"; do [[ "$a" == --in-place ]] && copy=(); done

mutants() {
    nice -n 19 cargo mutants --profile mutants "${copy[@]}" --output . "${args[@]}" "$@"
}

if [[ -z "$screen" ]]; then
    mutants --test-workspace=true -- --lib --tests
    exit
fi

# Tier 1: this package's tests (or the chosen targets). cargo-mutants exits 2 when mutants were
# missed and 3 on timeouts: that is what tier 2 is for.
targets=(-C --lib -C --tests)
if [[ "$screen" != package ]]; then
    targets=()
    IFS=, read -r -a names <<<"$screen"
    for t in "${names[@]}"; do
        if [[ "$t" == lib ]]; then targets+=(-C --lib); else targets+=(-C "--test=$t"); fi
    done
fi
status=0
mutants --test-workspace=false "${targets[@]}" || status=$?
if ((status != 0 && status != 2 && status != 3)); then exit "$status"; fi
# Tier 2: the survivors against the whole suite; --iterate renames mutants.out to mutants.out.old.
mutants --iterate --test-workspace=true -- --lib --tests || status=$?
cp mutants.out.old/outcomes.json mutants.out/screen-outcomes.json
exit "$status"
