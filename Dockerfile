# Dockerfile - circlemapd, the circlemap HTTP job service, as a container.
#
# Two stages on Debian 12 (bookworm-slim), so that the image carries the
# three programs and the shared libraries they load, not a compiler:
#
#   build    the -dev packages, then a Release build of circlemapd,
#            circlemap (the CLI) and make_sample with scripts/build.sh.
#   runtime  only the runtime libraries (libmicrohttpd12 + GnuTLS,
#            libjansson4, CHOLMOD from SuiteSparse, OpenBLAS, libstdc++6,
#            libhiredis0.14 for --store redis://),
#            curl for the HEALTHCHECK, a non-root user and /data.
#
#   docker build -t circlemapd .
#   docker run -d --name circlemapd -p 8080:8080 -v circlemap-data:/data \
#       --stop-timeout 45 circlemapd
#   curl -sS -H 'Content-Type: model/obj' --data-binary @sample.obj \
#       -H 'Prefer: wait=30' http://127.0.0.1:8080/v1/jobs
#
# The daemon listens on 0.0.0.0:8080 inside the container and keeps its jobs
# and results in /data (a volume: mount one so that accepted jobs survive a
# new container). Extra flags go after the image name and win over the
# ENTRYPOINT's ones and over CIRCLEMAPD_* variables (circlemapd --help lists
# them all), e.g. `docker run ... circlemapd --workers 2 --result-ttl 2h`.
#
# It runs as uid/gid 10001 (user "circlemap"), numeric so that Kubernetes'
# runAsNonRoot can check it. A named volume takes /data's ownership from the
# image; a bind-mounted host directory must be writable by uid 10001
# (`chown 10001:10001 DIR`), else circlemapd exits at once with status 1
# ("store: cannot create /data/lock: Permission denied").
#
# Stopping: SIGTERM drains (no new jobs; running ones get
# CIRCLEMAPD_DRAIN_SECONDS to finish, the rest stay queued on disk and run
# again at the next start). `docker stop` waits 10 s by default before it
# kills, so the image sets a 5 s drain: after it, cancelling the jobs still
# running waits for their current iteration (one sparse factorization, up
# to ~3 s on a 1M-face mesh), and an 8 s drain was measured to overrun the
# 10 s (podman stop, two 960K-face jobs: exit 137 after SIGKILL; the jobs
# were re-queued, nothing lost). Give --stop-timeout 45 and
# -e CIRCLEMAPD_DRAIN_SECONDS=30 to let long jobs finish instead of re-running.
#
# Memory: --max-memory (CIRCLEMAPD_MAX_MEMORY) is left to its default, which
# is the container's cgroup memory limit (cgroup v2 memory.max, v1
# memory.limit_in_bytes; `docker run --memory 4g`, a pod's
# resources.limits.memory) less 256 MiB for the daemon itself, or 80 % of
# the host's memory when the container has no limit. Jobs whose estimated
# peaks do not fit together wait in the queue, and one that alone would not
# fit is refused with 422 too_large, so the kernel's OOM killer is not what
# decides. The daemon logs the budget at start ("memory.budget") and
# /v1/info shows it (limits.max_memory_bytes); set the variable only to
# leave more (or less) room than the limit minus 256 MiB.

# Package versions are not pinned: bookworm's point and security updates
# replace them in the archive, and a pinned version would stop building.
ARG DEBIAN_IMAGE=debian:bookworm-slim

FROM ${DEBIAN_IMAGE} AS build
# The build packages of scripts/install-deps.sh, without those only the
# tests use (clang, python3, curl, openssl, node); tinygltf needs nlohmann-json.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        build-essential cmake pkg-config \
        libsuitesparse-dev libjansson-dev libmicrohttpd-dev libhiredis-dev \
        libtinygltf-dev nlohmann-json3-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Only the three programs the image ships (not the tests or the benchmark).
# circlemapd is a CMake target only when libmicrohttpd was found, so the -t
# also checks that the -dev packages above were enough.
RUN JOBS="$(nproc)" scripts/build.sh -t circlemapd -t circlemap -t make_sample \
        /build -DCMAKE_BUILD_TYPE=Release \
 && /build/circlemapd --version

FROM ${DEBIAN_IMAGE} AS runtime
LABEL org.opencontainers.image.title="circlemapd" \
      org.opencontainers.image.description="circlemap HTTP job service: discrete conformal UV maps with circle patterns" \
      org.opencontainers.image.version="0.1.0"
# libcholmod3 pulls AMD/CAMD/COLAMD/CCOLAMD, METIS and SuiteSparse_config;
# it needs some libblas.so.3 / liblapack.so.3, and naming
# libopenblas0-pthread in the same install makes that OpenBLAS rather than
# the slow reference BLAS. libmicrohttpd12 brings GnuTLS (--tls-cert).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        libmicrohttpd12 libjansson4 libcholmod3 libopenblas0-pthread libstdc++6 \
        libhiredis0.14 curl \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 circlemap \
 && useradd --system --uid 10001 --gid 10001 --home-dir /data --no-create-home \
        --shell /usr/sbin/nologin circlemap \
 && mkdir /data \
 && chown 10001:10001 /data \
 && chmod 0750 /data
COPY --from=build /build/circlemapd /build/circlemap /build/make_sample /usr/local/bin/
# Fits docker stop's default 10 s (see the top of this file).
ENV CIRCLEMAPD_DRAIN_SECONDS=5
USER 10001:10001
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
# Liveness only (/healthz answers 200 while the process serves); /readyz is
# for load balancers, it turns 503 while the queue is full or during a drain.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD ["curl", "-fsS", "-o", "/dev/null", "--max-time", "4", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["circlemapd", "--listen", "0.0.0.0:8080", "--data-dir", "/data"]
CMD []
