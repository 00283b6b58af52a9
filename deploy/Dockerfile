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
# The runtime packages: the Debian package of each library ibr names (readelf -d:
# NEEDED, resolved by ldd, owner by dpkg -S), so that the list follows the link line.
# Today: libabsl20220623 libgomp1 libgoogle-glog0v6 libgrpc++1.51 libgrpc29 libssl3
# libprotobuf32 libopencv-{core,imgproc,imgcodecs,calib3d,videoio,highgui}406 (and
# libc6 libgcc-s1 libstdc++6, in every base).
RUN set -e; bin=/usr/local/bin/ibr; : >/tmp/packages; \
    for lib in $(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do \
      path=$(ldd "$bin" | awk -v l="$lib" '$1 == l { print $3 }'); \
      real=$(readlink -f "$path"); \
      owner=$(dpkg -S "$real" 2>/dev/null || dpkg -S "${real#/usr}" 2>/dev/null \
              || dpkg -S "$path" 2>/dev/null) \
        || { echo "no Debian package holds $lib ($path)" >&2; exit 1; }; \
      echo "$owner" | head -n 1 | cut -d: -f1 >>/tmp/packages; \
    done; \
    mkdir -p /usr/local/share/ibr; \
    sort -u /tmp/packages >/usr/local/share/ibr/runtime-packages; \
    echo "runtime packages:" $(cat /usr/local/share/ibr/runtime-packages)

FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
# apt brings what those need in turn: OpenCV pulls GDAL and the image codecs
# (imgcodecs), Mesa and LLVM (core, through libglx0), FFmpeg and GStreamer (videoio)
# and Qt 5 (highgui), most of the image's size.
COPY --from=build /usr/local/share/ibr/runtime-packages /usr/local/share/ibr/runtime-packages
RUN apt-get update -q \
 && xargs -a /usr/local/share/ibr/runtime-packages \
      apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
# /data (scenes) and /out (viewer output) belong to the user, so that named volumes
# mounted there start out writable by it.
RUN groupadd --gid 10001 ibr \
 && useradd --uid 10001 --gid ibr --create-home --home-dir /home/ibr \
      --shell /usr/sbin/nologin ibr \
 && mkdir -p /data /out \
 && chown ibr:ibr /data /out
COPY --from=build /usr/local/bin/ibr /usr/local/bin/ibr
# Fail the build, not the first container, if a library is missing.
RUN ! ldd /usr/local/bin/ibr | grep 'not found' && ibr --help >/dev/null
USER ibr
WORKDIR /home/ibr
# No display in a container: Qt (linked through OpenCV's highgui) must not look for one.
ENV QT_QPA_PLATFORM=offscreen
# 7700: the tracker; 7701: the peers in deploy/docker-compose.yml.
EXPOSE 7700 7701
ENTRYPOINT ["ibr"]
CMD ["--help"]
