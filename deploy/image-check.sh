#!/usr/bin/env bash
# deploy/image-check.sh - build the repository's Dockerfile with buildah and
# check the image and a running container with podman, on a machine without
# a Docker engine or registry access (only Debian's apt mirror). Run as root:
#
#   deploy/image-check.sh                  # IMAGE_CHECK_SKIP_BUILD=1 reuses
#                                          # an existing localhost/circlemapd
# It installs buildah, podman, runc and debootstrap (if missing); makes
# docker.io/library/debian:bookworm-slim with debootstrap if podman's store
# has none (a stand-in for Docker Hub's image, built from the same archive);
# builds the image; then checks, each with PASS/FAIL:
#   1 image config: User 10001:10001, HEALTHCHECK on /healthz, ENTRYPOINT
#     circlemapd, EXPOSE 8080/tcp, VOLUME /data
#   2 /healthz, /readyz, /v1/info (JSON with "version") answer 200
#   3 a small OBJ job with Prefer: wait=30 succeeds; its result has vt lines
#   4 `podman healthcheck run` succeeds
#   5 the daemon runs as uid 10001 and can write /data
#   6 `podman stop` (SIGTERM) drains: exit code 0 and drain.done logged
#   7 a new container on the same named volume still serves the job's result
# Exit status: 0 when all pass, 1 when any fails, 2 when setup fails.
#
# Runtime flags: on VMs/sandboxes like the one this was written on, crun
# fails (setrlimit RLIMIT_NOFILE: Operation not permitted; "cgroups in
# hybrid mode not supported"), and runc too unless the rlimits it sets are
# within the ones the caller already has. Hence `--runtime runc` and explicit
# --ulimit nofile/nproc (IMAGE_CHECK_RUNTIME, IMAGE_CHECK_ULIMITS override
# them). Without systemd podman cannot schedule the HEALTHCHECK, so check 4
# runs it by hand; the "unable to get systemd connection" messages podman
# prints then are harmless and go to the log file, not the output.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
IMAGE=localhost/circlemapd:latest
BASE=docker.io/library/debian:bookworm-slim
MIRROR=http://deb.debian.org/debian
RUNTIME=${IMAGE_CHECK_RUNTIME:-runc}
read -r -a ULIMITS <<<"${IMAGE_CHECK_ULIMITS:---ulimit nofile=20000:20000 --ulimit nproc=4096:4096}"
TAG=imagecheck-$$
VOL=$TAG-data
WORK=$(mktemp -d /tmp/image-check.XXXXXX)
LOG=$WORK/podman.log
FAILS=0
START=$SECONDS

cleanup() {
    podman rm -f -t 0 "$TAG-a" "$TAG-b" >>"$LOG" 2>&1 || true
    podman volume rm -f "$VOL" >>"$LOG" 2>&1 || true
    rm -rf --one-file-system "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

say() { printf '== %s\n' "$*"; }
die() { printf 'SETUP FAILED: %s\n' "$*" >&2; [ -s "$LOG" ] && tail -n 20 "$LOG" >&2; exit 2; }
check() { # check NAME OK(0/1) WHAT-WAS-SEEN
    if [ "$2" = 0 ]; then echo "PASS $1: $3"; else echo "FAIL $1: $3"; FAILS=$((FAILS + 1)); fi
}
podrun() { podman --runtime "$RUNTIME" run "${ULIMITS[@]}" "$@" 2>>"$LOG"; }
http() { # http METHOD PATH [curl args...] -> body in $WORK/body, prints the status code
    local m=$1 p=$2; shift 2
    curl -sS -o "$WORK/body" -w '%{http_code}' --max-time 40 -X "$m" "$@" "http://127.0.0.1:$PORT$p" 2>>"$LOG" || true
}
start() { # start NAME: run the image on the volume and wait (30 s max) for /healthz
    podrun -d --name "$1" -p "127.0.0.1:$PORT:8080" -v "$VOL:/data" "$IMAGE" >>"$LOG" || die "podman run $1"
    local t=$((SECONDS + 30))
    until [ "$(http GET /healthz)" = 200 ]; do
        [ $SECONDS -lt $t ] || { podman logs "$1" >&2 || true; die "$1: no /healthz 200 within 30 s"; }
        sleep 0.5
    done
}
jget() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d.get(sys.argv[2], ""))' "$WORK/body" "$1" 2>/dev/null || true; }

[ "$(id -u)" = 0 ] || die "run as root (apt-get, podman's root store)"
export PATH=$PATH:/usr/sbin:/sbin

# --- tools -----------------------------------------------------------------
need=()
for p in buildah podman runc debootstrap curl python3; do
    command -v "$p" >/dev/null || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
    say "apt-get install ${need[*]}"
    timeout 600 apt-get update -qq >>"$LOG" 2>&1 || die "apt-get update"
    DEBIAN_FRONTEND=noninteractive timeout 900 apt-get install -y -qq "${need[@]}" >>"$LOG" 2>&1 || die "apt-get install"
fi

# --- base image --------------------------------------------------------------
if podman image exists "$BASE"; then
    say "base $BASE already in podman's store (not checked: may be debootstrapped)"
else
    say "base $BASE: NOT Docker Hub's image; debootstrapping Debian 12 minbase from $MIRROR"
    R=$WORK/rootfs
    timeout 900 debootstrap --variant=minbase bookworm "$R" "$MIRROR" >>"$LOG" 2>&1 || die debootstrap
    cat >"$R/etc/apt/sources.list" <<EOF
deb http://deb.debian.org/debian bookworm main
deb http://deb.debian.org/debian bookworm-updates main
deb http://deb.debian.org/debian-security bookworm-security main
EOF
    rm -rf "$R"/var/lib/apt/lists/* "$R"/var/cache/apt/*.bin "$R"/var/cache/apt/archives/*.deb
    tar -C "$R" --exclude='./dev/*' --exclude='./proc/*' --exclude='./sys/*' --numeric-owner -c . |
        timeout 300 podman import --change 'CMD ["bash"]' - "$BASE" >>"$LOG" 2>&1 || die "podman import"
    rm -rf --one-file-system "$R"
fi

# --- build -------------------------------------------------------------------
if [ "${IMAGE_CHECK_SKIP_BUILD:-0}" = 1 ] && podman image exists "$IMAGE"; then
    say "IMAGE_CHECK_SKIP_BUILD=1: reusing $IMAGE"
else
    say "buildah bud $REPO (its last 40 lines are shown if it fails)"
    t=$SECONDS
    timeout 1800 buildah bud --isolation chroot --format docker --layers -t circlemapd "$REPO" \
        >"$WORK/build.log" 2>&1 || { tail -n 40 "$WORK/build.log" >&2; die "buildah bud"; }
    say "built $IMAGE in $((SECONDS - t)) s"
fi

# --- 1. image config -----------------------------------------------------------
podman image inspect "$IMAGE" >"$WORK/inspect.json" || die "podman image inspect"
python3 - "$WORK/inspect.json" >"$WORK/cfg" <<'EOF' || true
import json, sys
d = json.load(open(sys.argv[1]))[0]
c = d.get("Config") or {}
hc = c.get("Healthcheck") or d.get("Healthcheck") or {}
rows = [
    ("user", c.get("User") == "10001:10001", c.get("User")),
    ("healthcheck", any("/healthz" in a for a in hc.get("Test") or []), " ".join(hc.get("Test") or ["none"])),
    ("entrypoint", (c.get("Entrypoint") or [""])[0] == "circlemapd", " ".join(c.get("Entrypoint") or ["none"])),
    ("expose", "8080/tcp" in (c.get("ExposedPorts") or {}), ",".join(c.get("ExposedPorts") or {}) or "none"),
    ("volume", "/data" in (c.get("Volumes") or {}), ",".join(c.get("Volumes") or {}) or "none"),
]
for name, ok, seen in rows:
    print(name, 0 if ok else 1, seen)
EOF
while read -r name ok seen; do check "1 image $name" "$ok" "$seen"; done <"$WORK/cfg"
[ -s "$WORK/cfg" ] || check "1 image config" 1 "could not parse podman image inspect"

# --- 2. probes -----------------------------------------------------------------
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
podman volume create "$VOL" >>"$LOG" 2>&1 || die "podman volume create"
say "container $TAG-a on 127.0.0.1:$PORT, volume $VOL"
start "$TAG-a"
for p in /healthz /readyz; do c=$(http GET $p); check "2 GET $p" "$([ "$c" = 200 ]; echo $?)" "HTTP $c"; done
c=$(http GET /v1/info); v=$(jget version)
check "2 GET /v1/info" "$([ "$c" = 200 ] && [ -n "$v" ]; echo $?)" "HTTP $c, version '${v:-none}'"

# --- 3. a job -------------------------------------------------------------------
# A flat 3x3 grid of vertices, 8 counter-clockwise triangles (a disk).
python3 - >"$WORK/grid.obj" <<'EOF'
for j in range(3):
    for i in range(3):
        print(f"v {i} {j} 0")
for j in range(2):
    for i in range(2):
        a = j * 3 + i + 1; b = a + 1; c = a + 3; d = c + 1
        print(f"f {a} {b} {d}\nf {a} {d} {c}")
EOF
c=$(http POST /v1/jobs -H 'Content-Type: model/obj' -H 'Prefer: wait=30' --data-binary "@$WORK/grid.obj")
JOB=$(jget id); st=$(jget state)
check "3 POST /v1/jobs" "$([ "$st" = succeeded ]; echo $?)" "HTTP $c, job ${JOB:-none}, state '${st:-none}'"
c=$(http GET "/v1/jobs/$JOB/result"); cp "$WORK/body" "$WORK/result.a"
n=$(grep -c '^vt ' "$WORK/result.a" || true)
check "3 GET result" "$([ "$c" = 200 ] && [ "$n" -gt 0 ]; echo $?)" "HTTP $c, $n vt lines"

# --- 4. healthcheck ---------------------------------------------------------------
timeout 30 podman healthcheck run "$TAG-a" >"$WORK/hc" 2>&1 && rc=0 || rc=$?
check "4 podman healthcheck run" "$rc" "exit $rc$(grep -v systemd "$WORK/hc" | tr '\n' ' ' | sed 's/^./, &/')"

# --- 5. user and /data --------------------------------------------------------------
u=$(timeout 20 podman exec "$TAG-a" id -u 2>>"$LOG" || echo '?')
# shellcheck disable=SC2016 # for awk in the container
pu=$(timeout 20 podman exec "$TAG-a" awk '/^Uid:/ {print $2}' /proc/1/status 2>>"$LOG" || echo '?')
check "5 uid" "$([ "$u" = 10001 ] && [ "$pu" = 10001 ]; echo $?)" "exec id -u $u, pid 1 uid $pu"
# shellcheck disable=SC2016 # for sh in the container
w=$(timeout 20 podman exec "$TAG-a" sh -c 'f=/data/.image-check; echo x >$f && rm $f && echo ok' 2>&1 || true)
check "5 /data writable" "$([ "$w" = ok ]; echo $?)" "${w:-nothing}"

# --- 6. SIGTERM drain ----------------------------------------------------------------
t=$SECONDS
timeout 30 podman stop "$TAG-a" >>"$LOG" 2>&1 || true
ec=$(podman inspect --format '{{.State.ExitCode}}' "$TAG-a" 2>>"$LOG" || echo '?')
check "6 podman stop" "$([ "$ec" = 0 ]; echo $?)" "exit code $ec after $((SECONDS - t)) s"
d=$(podman logs "$TAG-a" 2>&1 | grep -o '"event":"drain\.[a-z]*"' | paste -sd' ' || true)
check "6 drain logged" "$(grep -q 'drain.done' <<<"$d"; echo $?)" "${d:-no drain.* lines}"

# --- 7. durability ----------------------------------------------------------------------
say "container $TAG-b on the same volume"
start "$TAG-b"
c=$(http GET "/v1/jobs/$JOB/result")
same=$(cmp -s "$WORK/body" "$WORK/result.a" && echo "same bytes" || echo "differs")
check "7 result after new container" "$([ "$c" = 200 ] && [ "$same" = "same bytes" ]; echo $?)" "HTTP $c, $same"

echo "== $((SECONDS - START)) s, $FAILS failed"
[ "$FAILS" = 0 ]
