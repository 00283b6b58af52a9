# ibr in containers: two images from one build (context: the repository root).
#
#   docker build -f deploy/Dockerfile --target node   -t ibr-node:latest .
#   docker build -f deploy/Dockerfile --target viewer -t ibr-viewer:latest .
#
# or through deploy/docker-compose.yml, which builds both.
# - node: `ibrd` only (tracker, peer, origin, fetch, health), which links no OpenCV,
#   so the image carries no image stack (149 MB, 117 of them the Debian base).
# - viewer: `ibr`, every command (scene tools, render, view), with OpenCV's runtime
#   (721 MB: Debian's OpenCV pulls GDAL, FFmpeg, Mesa and Qt).
# The `build` stage installs the build dependencies with tools/install-deps.sh (the
# project's one list of Debian packages), builds both binaries without tests, and
# lists each binary's runtime packages (deploy/runtime-packages.sh: the packages of
# the libraries it links, so that the list follows the link line).
#
# No registry? deploy/build-base-image.sh debootstraps bookworm and imports it as
# debian:bookworm, so this file stays unchanged. The build needs the Debian mirror:
# the default build network reaches it where the host does; where it does not (a
# host-only resolver or proxy), build with `docker build --network host ...`.

FROM debian:bookworm AS build
ARG JOBS=
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# The dependency layer first, so that editing sources does not reinstall packages.
COPY tools/install-deps.sh tools/install-deps.sh
RUN bash tools/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN set -e; cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DIBR_BUILD_TESTS=OFF \
 && cmake --build /build --target ibr ibrd -j "${JOBS:-$(nproc)}" \
 && install -m 0755 /build/tools/ibr /build/tools/ibrd /usr/local/bin/ \
 && mkdir -p /usr/local/share/ibr \
 && for bin in ibr ibrd; do \
      bash deploy/runtime-packages.sh /usr/local/bin/$bin >/usr/local/share/ibr/$bin.packages; \
      echo "$bin runtime packages:" $(cat /usr/local/share/ibr/$bin.packages); \
    done

# What both runtime images share: the unprivileged user, and /data (scenes), /tls
# (the swarm's identities, docker-compose.yml) and /out (viewer output) owned by it,
# so that named volumes mounted there start out writable by it.
FROM debian:bookworm AS runtime
ENV DEBIAN_FRONTEND=noninteractive
RUN groupadd --gid 10001 ibr \
 && useradd --uid 10001 --gid ibr --create-home --home-dir /home/ibr \
      --shell /usr/sbin/nologin ibr \
 && mkdir -p /data /out /tls \
 && chown ibr:ibr /data /out /tls
WORKDIR /home/ibr
# 7700: the tracker; 7701: the peers in deploy/docker-compose.yml.
EXPOSE 7700 7701

FROM runtime AS node
COPY --from=build /usr/local/share/ibr/ibrd.packages /usr/local/share/ibr/ibrd.packages
RUN apt-get update -q \
 && xargs -a /usr/local/share/ibr/ibrd.packages \
      apt-get install -y -q --no-install-recommends \
 && apt-get clean && rm -rf /var/lib/apt/lists/*
COPY --from=build /usr/local/bin/ibrd /usr/local/bin/ibrd
# Fail the build, not the first container, if a library is missing.
RUN ! ldd /usr/local/bin/ibrd | grep 'not found' && ibrd --help >/dev/null
USER ibr
ENTRYPOINT ["ibrd"]
CMD ["--help"]

FROM runtime AS viewer
COPY --from=build /usr/local/share/ibr/ibr.packages /usr/local/share/ibr/ibr.packages
RUN apt-get update -q \
 && xargs -a /usr/local/share/ibr/ibr.packages \
      apt-get install -y -q --no-install-recommends \
 && apt-get clean && rm -rf /var/lib/apt/lists/*
COPY --from=build /usr/local/bin/ibr /usr/local/bin/ibr
RUN ! ldd /usr/local/bin/ibr | grep 'not found' && ibr --help >/dev/null
USER ibr
ENTRYPOINT ["ibr"]
CMD ["--help"]
