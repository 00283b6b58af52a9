#!/usr/bin/env bash
# Builds the Debian bookworm base image locally, for Docker engines with no
# registry to pull from: debootstrap a minimal bookworm into a folder, then
# `docker import` it under the tag the Dockerfile's FROM names, so that the
# Dockerfile stays the one a user with a registry builds unchanged.
#
#   deploy/build-base-image.sh [TAG]     (default TAG: debian:bookworm)
#
# Idempotent: an existing image with the tag is kept. Needs root (debootstrap)
# and takes the Debian mirror from this machine's apt configuration.
set -euo pipefail

tag="${1:-debian:bookworm}"

if ! command -v docker >/dev/null 2>&1; then
  echo "build-base-image: docker is not installed" >&2
  exit 1
fi
if docker image inspect "$tag" >/dev/null 2>&1; then
  echo "build-base-image: $tag already exists"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "build-base-image: run as root (debootstrap needs it)" >&2
  exit 1
fi
if ! command -v debootstrap >/dev/null 2>&1; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends debootstrap
fi

# The first Debian mirror apt uses here (deb822 .sources or a one-line list).
mirror=$(sed -n 's/^URIs:[[:space:]]*//p' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -n1 | cut -d' ' -f1)
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list ]; then
  mirror=$(awk '$1 == "deb" { print $2; exit }' /etc/apt/sources.list)
fi
if [ -z "$mirror" ]; then
  echo "build-base-image: no Debian mirror found in /etc/apt; configure apt first" >&2
  exit 1
fi

rootfs=$(mktemp -d -p /var/tmp)
log="$rootfs.log"
trap 'rm -rf "$rootfs" "$log"' EXIT
echo "build-base-image: debootstrap bookworm from $mirror into $rootfs (a few minutes)"
debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$log" 2>&1 || {
  tail -n 20 "$log" >&2
  exit 1
}
rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
tar -C "$rootfs" -c . | docker import -c 'CMD ["/bin/bash"]' - "$tag"
echo "build-base-image: imported $tag"
