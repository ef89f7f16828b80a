# shellcheck shell=bash
# setup.sh - make the npm clients of tests/clients/ usable (sourced by the
# integration tests that run them, not run on its own).
#
# clients_setup installs the pinned packages of package-lock.json into
# tests/clients/node_modules with `npm ci` (gitignored; shared by every
# build directory, so the Release and ASan stages of scripts/test.sh
# install once). A stamp file holding the SHA-256 of package.json and
# package-lock.json makes a second call free; a changed lock installs again.
# An flock keeps two test runs from installing into the same directory at
# once.
#
# When node or npm is missing, too old, or the install fails (no registry):
# under CI=true the test fails, because scripts/install-deps.sh installs
# node and npm and CI must run these checks; otherwise the test is skipped
# (exit 77) with the reason, so a developer without network can still run
# the rest of the suite.
#
# Sets CLIENTS_DIR (absolute) and NODE; exports the Redocly CLI switches
# that keep it from calling home (telemetry, update check).

CLIENTS_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
NODE=node
export REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true NO_UPDATE_NOTIFIER=1

# clients_unavailable REASON: fail under CI, skip otherwise.
clients_unavailable() {
    if [[ "${CI:-}" == "true" ]]; then
        fail "the npm clients are needed under CI=true: $1"
    fi
    echo "${CM_TEST_NAME:-clients}: skipped: $1 (scripts/install-deps.sh installs node and npm; the packages come from the npm registry)"
    exit 77
}

clients_setup() {
    command -v node >/dev/null 2>&1 || clients_unavailable "node is not installed"
    command -v npm >/dev/null 2>&1 || clients_unavailable "npm is not installed"
    local major
    major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
    (( major >= 18 )) || clients_unavailable "node $(node --version 2>/dev/null) is older than 18"
    local want stamp="$CLIENTS_DIR/node_modules/.circlemap-install.sha256"
    want=$(cat "$CLIENTS_DIR/package.json" "$CLIENTS_DIR/package-lock.json" | sha256sum | cut -d' ' -f1)
    if [[ -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
        return 0
    fi
    local log="${CM_T:-/tmp}/npm-ci.log" t0=$SECONDS rc=0
    echo "${CM_TEST_NAME:-clients}: npm ci in $CLIENTS_DIR (node $(node --version), npm $(npm --version))"
    (
        flock 9 || exit 1
        # another run may have finished the install while this one waited
        [[ -f "$stamp" && "$(cat "$stamp")" == "$want" ]] && exit 0
        cd "$CLIENTS_DIR" &&
            npm ci --ignore-scripts --no-audit --no-fund --loglevel=warn \
                --fetch-retries=2 --fetch-timeout=120000 &&
            echo "$want" >"$stamp"
    ) 9>"$CLIENTS_DIR/.install.lock" >"$log" 2>&1 || rc=$?
    if (( rc != 0 )); then
        tail -n 20 "$log" >&2
        clients_unavailable "npm ci failed (exit $rc; log above)"
    fi
    echo "${CM_TEST_NAME:-clients}: npm ci took $((SECONDS - t0)) s"
}
