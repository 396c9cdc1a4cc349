# lanecastd in a container. Two stages on Debian 12:
#  - build: the build dependencies only, then the sources (copied after the package layer, so a
#    source change reuses it), and a Release build of the binaries for the documented ISA
#    baseline, x86-64-v3 (AVX2 + FMA; never the build machine's own in an image). OpenBLAS still
#    picks its SGEMM kernels for the CPU it runs on. The test suite is CI's (the README's test
#    command), not the image's.
#  - runtime: the binaries, their runtime libraries, the shipped models and the DDS configs; a
#    non-root user; a HEALTHCHECK on /healthz (kept by Docker, and by podman/buildah with
#    `--format docker`: the OCI format has no health checks). Models are a volume (/models) so
#    they can be hot-swapped; the DDS configuration comes from CYCLONEDDS_URI.
# CYCLONEDDS=fixed (the default) also builds Cyclone DDS 0.10.5 from Debian's source package with
# the upstream fix for the key-map leak of Debian 12's 0.10.2 (scripts/build-cyclonedds; without
# it lanecastd keeps ~0.34 KB per distinct vehicle id: docs/service.md, "Memory and vehicle ids"),
# and the binaries run on it; CYCLONEDDS=debian keeps Debian's library alone.
# scripts/test-image builds this image with podman and checks it; deploy/README.md has its output.
ARG CYCLONEDDS=fixed
FROM debian:12 AS build
ARG CYCLONEDDS
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      build-essential cmake ninja-build pkg-config cyclonedds-dev cyclonedds-tools \
      libeigen3-dev nlohmann-json3-dev libspdlog-dev libfmt-dev libopenblas-dev \
      libcpp-httplib-dev libssl-dev curl ca-certificates patch \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# Cyclone's fixed build changes rarely: its layer outlives every change to lanecast's sources.
COPY scripts/build-cyclonedds scripts/
COPY scripts/cyclonedds/ scripts/cyclonedds/
RUN mkdir -p /opt/cyclonedds/lib \
 && if [ "$CYCLONEDDS" = fixed ]; then bash scripts/build-cyclonedds /opt/cyclonedds; fi
COPY . .
RUN cmake -S . -B build/image -G Ninja -DCMAKE_BUILD_TYPE=Release -DLANECAST_ARCH=x86-64-v3 \
      -DLANECAST_BUILD_TESTS=OFF -DLANECAST_BUILD_BENCH=OFF \
 && cmake --build build/image --target lanecastd lanecast

FROM debian:12-slim AS runtime
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends \
      libddsc0debian libspdlog1.10 libfmt9 libopenblas0-pthread libssl3 libcpp-httplib0.11 \
      ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin lanecast
COPY --from=build /src/build/image/service/lanecastd /usr/local/bin/lanecastd
COPY --from=build /src/build/image/cli/lanecast /usr/local/bin/lanecast
COPY models/ /models/
COPY deploy/cyclonedds/ /etc/lanecast/cyclonedds/
# Empty with CYCLONEDDS=debian: Debian's libddsc is then the one loaded.
COPY --from=build /opt/cyclonedds/lib/ /opt/cyclonedds/lib/
ENV CYCLONEDDS_URI=file:///etc/lanecast/cyclonedds/lan.xml LD_LIBRARY_PATH=/opt/cyclonedds/lib
USER 10001
VOLUME ["/models"]
# 9464: /healthz, /readyz, /metrics. DDS (domain 0) uses UDP 7400-7401 (multicast) and 7410 +
# 2 x participant index and the next port (unicast). Multicast discovery does not cross a
# bridge network: run with host networking, or give peers (deploy/README.md).
EXPOSE 9464 7400-7401/udp 7410-7431/udp
# /healthz answers while the ingestion loop turns; the port is the service's default.
HEALTHCHECK --interval=10s --timeout=2s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:9464/healthz || exit 1
ENTRYPOINT ["/usr/local/bin/lanecastd"]
CMD ["--model", "/models/default.json", "--http.address=0.0.0.0"]
