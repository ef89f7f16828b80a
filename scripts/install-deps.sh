#!/usr/bin/env bash
# install-deps.sh - install the Debian 12 packages circlemap builds and tests with.
#
# Idempotent: asks dpkg which packages are already installed and runs
# `apt-get update` + `apt-get install` only for the missing ones, so a second
# run does nothing and needs no network. Works as root directly, otherwise
# through sudo when sudo exists. Set CM_SKIP_DEPS=1 to skip it entirely (for
# machines that are not Debian and have the libraries some other way).
#
# Why each package:
#   build-essential cmake pkg-config   the C/C++ toolchain and the build
#   clang libclang-rt-14-dev           libFuzzer and the sanitizer runtimes for clang
#   libsuitesparse-dev                 CHOLMOD (sparse Cholesky for Newton, paper 4.2)
#   libopenblas0-pthread               a fast BLAS under CHOLMOD's supernodal factorisation
#   libjansson-dev                     JSON (stats files, the API documents)
#   libmicrohttpd-dev                  the HTTP daemon (server/)
#   libtinygltf-dev nlohmann-json3-dev  glTF input (core/io/gltf.cc; tinygltf needs nlohmann json)
#   python3                            shared/tools scripts (mesh checks, subdivision)
#   python3-yaml                       reading deploy/k8s/*.yaml in test_deploy_files
#   curl                               the daemon's integration tests
#   openssl                            a self-signed certificate for the TLS integration test
#   libhiredis-dev                     the Redis client of circlemapd's shared store (--store redis://)
#   redis-server                       the tests' own Redis (started on a free loopback port by
#                                      the tests; the Debian service is never started by the project)
#   nodejs npm                         the npm clients of tests/clients/ (Khronos glTF validator,
#                                      three.js, Redocly's OpenAPI linter) that
#                                      tests/integration/test_gltf_clients.sh runs on the daemon's output
#
# A node and an npm already on PATH count as installed even when dpkg does
# not list Debian's package of that name: NodeSource's `nodejs` package
# bundles npm (dpkg lists no `npm`) and conflicts with Debian's `npm`, so
# asking apt for it would fail on such a machine.
set -euo pipefail

PACKAGES=(
    build-essential cmake pkg-config
    clang libclang-rt-14-dev
    libsuitesparse-dev libopenblas0-pthread
    libjansson-dev libmicrohttpd-dev libtinygltf-dev nlohmann-json3-dev
    python3 python3-yaml curl openssl
    libhiredis-dev redis-server
    nodejs npm
)

# package -> a command that, when on PATH, means it is there already (see above)
declare -A PROVIDED_BY_COMMAND=([nodejs]=node [npm]=npm)

# installed PACKAGE: dpkg has it, or its command comes from elsewhere.
installed() {
    local status cmd
    status=$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null || true)
    [[ "$status" == "install ok installed" ]] && return 0
    cmd="${PROVIDED_BY_COMMAND[$1]:-}"
    [[ -n "$cmd" ]] && command -v "$cmd" >/dev/null 2>&1
}

log() { printf 'install-deps: %s\n' "$*"; }

if [[ "${CM_SKIP_DEPS:-0}" == "1" ]]; then
    log "CM_SKIP_DEPS=1: not checking system packages"
    exit 0
fi

if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
    log "this is not a Debian-like system (no dpkg-query/apt-get)."
    log "install these packages' equivalents by hand, then rerun with CM_SKIP_DEPS=1:"
    log "  ${PACKAGES[*]}"
    exit 1
fi

missing=()
for p in "${PACKAGES[@]}"; do
    installed "$p" || missing+=("$p")
done

if [[ ${#missing[@]} -eq 0 ]]; then
    log "all ${#PACKAGES[@]} packages already installed"
    exit 0
fi

log "missing: ${missing[*]}"

SUDO=()
if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
        log "not root: using sudo"
    else
        log "not root and sudo is not available: run as root: apt-get install ${missing[*]}"
        exit 1
    fi
fi

# Debian's redis-server package enables and starts the system service when
# it is installed; the tests start their own (tests/integration/
# redis_lib.sh), and a Redis listening on 6379 is not the project's to
# leave behind. So, when the machine has no policy-rc.d of its own (a
# container's usually does, and says no to every service), one is put
# there for the length of the install that refuses redis-server alone,
# and the unit is disabled afterwards.
POLICY=/usr/sbin/policy-rc.d
made_policy=0
if [[ " ${missing[*]} " == *" redis-server "* && ! -e "$POLICY" ]]; then
    printf '#!/bin/sh\n# circlemap scripts/install-deps.sh, during apt-get install only\ncase "$1" in redis|redis-server) exit 101 ;; esac\nexit 0\n' |
        "${SUDO[@]}" tee "$POLICY" >/dev/null
    "${SUDO[@]}" chmod 755 "$POLICY"
    made_policy=1
    trap '"${SUDO[@]}" rm -f "$POLICY"' EXIT
fi

export DEBIAN_FRONTEND=noninteractive
log "running: apt-get update"
"${SUDO[@]}" apt-get update
log "running: apt-get install -y --no-install-recommends ${missing[*]}"
"${SUDO[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
if [[ "$made_policy" == 1 ]]; then
    "${SUDO[@]}" rm -f "$POLICY"
    trap - EXIT
    if [[ -d /run/systemd/system ]] && command -v systemctl >/dev/null 2>&1; then
        "${SUDO[@]}" systemctl disable --now redis-server >/dev/null 2>&1 || true
        log "redis-server: the system service is disabled (the tests start their own)"
    fi
fi

# Check again, so that a package apt silently skipped is reported here
# rather than as a confusing CMake error later.
still=()
for p in "${missing[@]}"; do
    installed "$p" || still+=("$p")
done
if [[ ${#still[@]} -gt 0 ]]; then
    log "still missing after install: ${still[*]}"
    exit 1
fi
log "installed ${#missing[@]} package(s)"
