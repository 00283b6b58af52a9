# ibr in a container: one image for the tracker, the peers, the scene tools and the viewer.
#
#   docker build -f deploy/Dockerfile -t ibr:latest .      (context: the repository root)
#
# or through deploy/docker-compose.yml. Two stages: `build` installs the build
# dependencies with tools/install-deps.sh (the project's one list of Debian packages),
# configures without tests and builds the `ibr` target only; the runtime stage holds the
# shared libraries ibr links against and the binary, run as an unprivileged user.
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
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DIBR_BUILD_TESTS=OFF \
 && cmake --build /build --target ibr -j "${JOBS:-$(nproc)}" \
 && install -m 0755 /build/tools/ibr /usr/local/bin/ibr

FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
# The packages of the libraries ibr names (readelf -d: NEEDED); apt brings what they
# need in turn (OpenCV's imgcodecs pulls GDAL and the image codecs, most of the size).
# libc6, libstdc++6 and libgcc-s1 are in every Debian base.
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
      libabsl20220623 \
      libgomp1 \
      libgoogle-glog0v6 \
      libgrpc++1.51 \
      libgrpc29 \
      libopencv-calib3d406 \
      libopencv-core406 \
      libopencv-imgcodecs406 \
      libopencv-imgproc406 \
      libprotobuf32 \
      libssl3 \
 && rm -rf /var/lib/apt/lists/*
# /data (scenes) and /out (viewer output) belong to the user, so that named volumes
# mounted there start out writable by it.
RUN groupadd --system --gid 10001 ibr \
 && useradd --system --uid 10001 --gid ibr --create-home --home-dir /home/ibr \
      --shell /usr/sbin/nologin ibr \
 && mkdir -p /data /out \
 && chown ibr:ibr /data /out
COPY --from=build /usr/local/bin/ibr /usr/local/bin/ibr
# Fail the build, not the first container, if a library is missing.
RUN ! ldd /usr/local/bin/ibr | grep 'not found' && ibr --help >/dev/null
USER ibr
WORKDIR /home/ibr
# 7700: the tracker; 7701: the peers in deploy/docker-compose.yml.
EXPOSE 7700 7701
ENTRYPOINT ["ibr"]
CMD ["--help"]
