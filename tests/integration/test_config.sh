#!/usr/bin/env bash
# test_config.sh - settings: --help lists every flag with its environment
# variable; --version; a variable sets a value, a flag wins over it; sizes
# and durations take suffixes; bad values and unknown flags stop the
# start-up with exit status 1 and a message; a second daemon on the same
# data directory is refused.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

"$CM_DAEMON" --help >"$CM_T/help.txt" 2>&1
expect_eq "--help exit status" "$?" 0
for f in listen data-dir workers queue-length max-upload max-faces job-timeout result-ttl drain-seconds \
         max-wait max-attempts connection-timeout max-connections per-ip-connections token-file tls-cert tls-key; do
    env=CIRCLEMAPD_$(echo "$f" | tr 'a-z-' 'A-Z_')
    check "--help lists --$f" grep -q -- "--$f " "$CM_T/help.txt"
    check "--help lists $env" grep -q "env $env" "$CM_T/help.txt"
done
expect_eq "--version" "$("$CM_DAEMON" --version)" "circlemapd 0.1.0"

bad() { # bad DESCRIPTION ARGS...: start-up must fail with status 1 and a message
    local what="$1"
    shift
    "$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$CM_T/bad" "$@" >"$CM_T/bad.out" 2>"$CM_T/bad.err"
    expect_eq "$what: exit status" "$?" 1
    check "$what: a message" grep -q 'circlemapd:' "$CM_T/bad.err"
}
bad "unknown flag" --colour blue
bad "zero workers" --workers 0
bad "bad size" --max-upload 12Q
bad "bad duration" --result-ttl soon
bad "missing value" --workers
bad "TLS key without certificate" --tls-key "$CM_T/nothing"
CIRCLEMAPD_QUEUE_LENGTH=many bad "bad environment value"
bad "bad listen address" --listen nowhere

CIRCLEMAPD_WORKERS=3 CIRCLEMAPD_QUEUE_LENGTH=5 CIRCLEMAPD_MAX_UPLOAD=1.5M CIRCLEMAPD_JOB_TIMEOUT=90s \
    CIRCLEMAPD_MAX_FACES=12345 start_daemon "$CM_T/data" --queue-length 7 --result-ttl 1.5h
req GET /v1/info
expect_eq "workers from the environment" "$(body_get limits.workers)" 3
expect_eq "a flag wins over the environment" "$(body_get limits.queue_capacity)" 7
expect_eq "size with suffix" "$(body_get limits.max_upload_bytes)" 1572864
expect_eq "duration with suffix" "$(body_get limits.job_time_limit_s)" 90.0
expect_eq "max faces" "$(body_get limits.max_faces)" 12345
expect_eq "result TTL" "$(body_get limits.result_ttl_s)" 5400.0
FIRST_PID=$DAEMON_PID

# the same data directory is locked
"$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$CM_T/data" 2>"$CM_T/second.err"
expect_eq "a second daemon on the same data directory" "$?" 1
check "it says why" grep -q 'in use' "$CM_T/second.err"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0

# --listen and --data-dir from the environment
CIRCLEMAPD_LISTEN=127.0.0.1:0 CIRCLEMAPD_DATA_DIR="$CM_T/envdata" "$CM_DAEMON" 2>"$CM_T/env.log" &
DAEMON_PID=$!
CM_PIDS+=("$DAEMON_PID")
for i in $(seq 1 100); do grep -q '"event":"listening"' "$CM_T/env.log" && break; sleep 0.1; done
check "CIRCLEMAPD_DATA_DIR is used" test -d "$CM_T/envdata/jobs"
check "CIRCLEMAPD_LISTEN is used" grep -q '"listen":"127.0.0.1:0"' "$CM_T/env.log"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
