# redis_lib.sh - a private redis-server for the integration tests (sourced
# by lib.sh, not run).
#
# redis_start starts redis-server on a free loopback port (the kernel picks
# one: python3 binds port 0 and closes it, so another process could take it
# in between; the start is tried again on a fresh port then) with its
# files in a directory under the test's temporary directory, with the
# settings under which an acknowledged write survives a crash (appendonly
# yes, appendfsync always) and no snapshots. It is killed by lib.sh's EXIT
# trap like the daemons; redis_stop stops it before that. Never the
# system's service: no configuration file, no fixed port.

# redis_start [NAME]: start it (NAME: its directory, default "redis"); sets
# REDIS_PID, REDIS_PORT, REDIS_DIR, REDIS_LOG.
redis_start() {
    local name="${1:-redis}" try i
    command -v redis-server >/dev/null || fail "redis-server is needed (scripts/install-deps.sh installs it)"
    command -v redis-cli >/dev/null || fail "redis-cli is needed (scripts/install-deps.sh installs redis-server)"
    REDIS_DIR="$CM_T/$name"
    mkdir -p "$REDIS_DIR"
    for try in 1 2 3; do
        [[ -n "${REDIS_KEEP_PORT:-}" ]] && REDIS_PORT=$REDIS_KEEP_PORT ||
            REDIS_PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
        REDIS_LOG="$REDIS_DIR/redis.log"
        redis-server --port "$REDIS_PORT" --bind 127.0.0.1 --dir "$REDIS_DIR" --appendonly yes \
            --appendfsync always --save '' --daemonize no --logfile "$REDIS_LOG" ${REDIS_FLAGS:-} &
        REDIS_PID=$!
        CM_PIDS+=("$REDIS_PID")
        for i in $(seq 1 100); do
            [[ "$(redis-cli -p "$REDIS_PORT" ping 2>/dev/null)" == PONG ]] && return 0
            kill -0 "$REDIS_PID" 2>/dev/null || break
            sleep 0.05
        done
        kill -9 "$REDIS_PID" 2>/dev/null
        wait "$REDIS_PID" 2>/dev/null
        [[ -n "${REDIS_KEEP_PORT:-}" ]] && sleep 0.5
    done
    fail "redis-server did not start (last port $REDIS_PORT; log: $(tail -n 3 "$REDIS_LOG" 2>/dev/null))"
}

# redis_restart: start it again on the same port and directory (after
# redis_stop or a kill): what the append-only file kept comes back.
redis_restart() {
    REDIS_KEEP_PORT=$REDIS_PORT redis_start "$(basename "$REDIS_DIR")"
}

# redis_stop [SIGNAL]: signal it (default TERM) and wait for it to exit.
redis_stop() {
    kill "-${1:-TERM}" "$REDIS_PID" 2>/dev/null || true
    wait "$REDIS_PID" 2>/dev/null || true
}

# rcli ARGS...: redis-cli on the test's server (DB 0 unless -n is given).
rcli() { redis-cli -p "$REDIS_PORT" "$@"; }

# Several daemons on one Redis (test_redis_queue.sh, test_redis_cluster.sh):
# the caller sets FLAGS (the flags every daemon gets) and starts them with
# start_n; PIDS, BASES and LOGS hold each one's pid, base URL and log.
PIDS=() BASES=() LOGS=()
# start_n N [FLAGS...]: daemon number N (0-2), replacing an earlier one
start_n() {
    local n="$1"
    shift
    start_daemon "$CM_T/data$n" "${FLAGS[@]}" "$@"
    PIDS[$n]=$DAEMON_PID BASES[$n]=$BASE LOGS[$n]=$DAEMON_LOG
}
# on N: make the next req go to daemon N
on() { BASE=${BASES[$1]}; DAEMON_LOG=${LOGS[$1]}; }
# events EVENT JOB: how many times the event was logged for the job, all daemons
events() { cat "$CM_T"/daemon.*.log | grep -c "\"event\":\"$1\",\"job_id\":\"$2\"" ; }
