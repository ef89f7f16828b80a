# compose.yaml - circlemapd scaled out on one machine: Redis and three
# daemons behind one port each (docs/scale-out.md), for trying the shared
# store and queue; deploy/k8s-scaled is the same for a cluster.
#
#   echo "$(openssl rand -hex 24)" > deploy/redis.password   # not in git
#   docker compose -f deploy/compose.yaml up --build          # or: podman-compose
#   curl -sS -H 'Content-Type: model/obj' --data-binary @sample.obj http://127.0.0.1:8081/v1/jobs
#   curl -sS http://127.0.0.1:8082/v1/jobs/<id>                # any daemon answers
#
# Redis keeps its append-only file (appendfsync always) in the volume
# redis-data; the daemons keep nothing of their own (/data is only the
# upload spool). Stop one daemon (docker compose stop circlemapd-2): its
# running jobs go back to the queue and the others take them.
name: circlemap
services:
  redis:
    image: redis:7.0
    command:
      - sh
      - -c
      - >-
        exec redis-server --appendonly yes --appendfsync always --save ''
        --maxmemory 2gb --maxmemory-policy noeviction
        --requirepass "$$(cat /run/secrets/redis_password)"
    secrets: [redis_password]
    volumes: [redis-data:/data]
    healthcheck:
      test: ["CMD-SHELL", "REDISCLI_AUTH=\"$$(cat /run/secrets/redis_password)\" redis-cli ping | grep -q PONG"]
      interval: 5s
      retries: 10
  circlemapd-1: &daemon
    build: ..
    image: circlemapd:0.1.0
    depends_on:
      redis:
        condition: service_healthy
    environment:
      CIRCLEMAPD_STORE: redis://redis:6379/0
      CIRCLEMAPD_REDIS_PASSWORD_FILE: /run/secrets/redis_password
      CIRCLEMAPD_LEASE_SECONDS: "15"
      CIRCLEMAPD_WORKERS: "1"
    secrets: [redis_password]
    stop_grace_period: 45s
    restart: unless-stopped
    ports: ["127.0.0.1:8081:8080"]
  circlemapd-2:
    <<: *daemon
    ports: ["127.0.0.1:8082:8080"]
  circlemapd-3:
    <<: *daemon
    ports: ["127.0.0.1:8083:8080"]
secrets:
  redis_password:
    file: ./redis.password
volumes:
  redis-data:
