# mocast's container image: mocastd (the entrypoint) and the mocast tool,
# built from this source tree on Debian 12. Build it with scripts/image
# (podman or docker; it makes the Debian 12 base with debootstrap where no
# base image can be pulled), or by hand from the repository's root:
#   podman build --format docker -f deploy/Dockerfile -t localhost/mocast:dev .
# Ports: 50051 gRPC (MotionService, grpc.health.v1, reflection), 9464 the
# Prometheus endpoint at /metrics.
ARG BASE=docker.io/library/debian:bookworm-slim

# --- build: Debian's toolchain and the libraries of scripts/setup ---------
FROM ${BASE} AS build
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q && apt-get install -y -q --no-install-recommends \
      build-essential cmake ninja-build pkg-config ca-certificates \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler \
      libeigen3-dev libabsl-dev libgtest-dev libgmock-dev libbenchmark-dev \
      libcli11-dev nlohmann-json3-dev prometheus-cpp-dev zlib1g-dev \
      libzstd-dev libnats-dev libcivetweb-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
ARG JOBS=2
RUN rm -rf build* \
    && cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
    && cmake --build /build -j"${JOBS}" --target mocastd mocast \
    && install -d /out/bin \
    && install -s -m 0755 /build/server/mocastd /build/client/mocast /out/bin/
# The runtime stage installs exactly the Debian packages that own the
# shared libraries the two binaries load (ldd -> dpkg -S), so the list
# follows the code's dependencies without being kept by hand.
RUN ldd /out/bin/mocastd /out/bin/mocast | awk '/=> \//{print $3}' | sort -u \
      | xargs -r readlink -f | xargs -r dpkg -S | cut -d: -f1 | sort -u \
      > /out/runtime-packages \
    && cat /out/runtime-packages

# --- runtime: the binaries, their shared libraries, a non-root user --------
FROM ${BASE}
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/runtime-packages /usr/share/mocast/runtime-packages
RUN apt-get update -q \
    && xargs -a /usr/share/mocast/runtime-packages \
         apt-get install -y -q --no-install-recommends \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin \
    && groupadd --system --gid 10001 mocast \
    && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent \
         --no-create-home --shell /usr/sbin/nologin mocast
COPY --from=build /out/bin/mocastd /out/bin/mocast /usr/local/bin/
ARG VERSION=0.1.0
ARG REVISION=unknown
ARG CREATED=unknown
LABEL org.opencontainers.image.title="mocast" \
      org.opencontainers.image.description="mocastd, the mocast motion streaming server (gRPC 50051, Prometheus /metrics 9464), with the mocast tool" \
      org.opencontainers.image.version="${VERSION}" \
      org.opencontainers.image.revision="${REVISION}" \
      org.opencontainers.image.created="${CREATED}" \
      org.opencontainers.image.base.name="debian:bookworm"
USER 10001:10001
EXPOSE 50051 9464
# A gRPC health check (grpc.health.v1) by the mocast tool beside the server.
HEALTHCHECK --interval=10s --timeout=5s --start-period=5s --retries=3 \
  CMD ["/usr/local/bin/mocast", "health", "--server", "127.0.0.1:50051", "--timeout", "4"]
ENTRYPOINT ["/usr/local/bin/mocastd"]
CMD ["--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464"]
