# tests/cli/lib.sh - what the CLI tests that check with check() share;
# sourced, not a test (ctest runs tests/cli/test_*.sh).
#
#   source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
#   cli_test_init NAME [SHARED_MESH]   ROOT, CLI, TMP (removed at exit);
#                                      with SHARED_MESH: MESH, or exit 77
#   check DESCRIPTION 'SHELL TEST'     prints ok/FAIL, counts failures
#   cli_test_finish                    exit 1 if any check failed

cli_test_init() {
    TEST_NAME="$1"
    ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
    CLI="${CM_CLI:-$ROOT/build/circlemap}"
    if [[ ! -x "$CLI" ]]; then echo "$TEST_NAME: '$CLI' is not an executable" >&2; exit 1; fi
    if [[ $# -ge 2 ]]; then
        MESH="${CM_SHARED_MESHES:-$ROOT/../shared/data/meshes}/$2"
        if [[ ! -f "$MESH" ]]; then echo "$TEST_NAME: $MESH not found: skipped"; exit 77; fi
    fi
    TMP="$(mktemp -d "${TMPDIR:-/tmp}/cm-$TEST_NAME.XXXXXX")"
    trap 'rm -rf "$TMP"' EXIT
    fails=0
}

check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fails=$((fails + 1)); fi; }

cli_test_finish() {
    if [[ $fails -gt 0 ]]; then echo "$TEST_NAME: $fails check(s) failed"; exit 1; fi
    echo "$TEST_NAME: all checks passed"
}

# clients_ready: tests/clients installed (npm ci from the lock, once: see
# tests/clients/setup.sh), in a subshell so that a missing node skips only
# the part of a test that needs it (the caller decides: under CI=true that
# part fails instead).
clients_ready() {
    command -v node >/dev/null && command -v npm >/dev/null || return 1
    ( source "$ROOT/tests/clients/setup.sh"; CM_T="$TMP" clients_setup ) >/dev/null 2>&1
}
