# Redis for the trackers of deploy/stack.yml (`ibr tracker --store redis://redis:6379`):
# Debian's redis-server (7.0, the one the tracker tests use) on the local
# debian:bookworm (deploy/build-base-image.sh where no registry serves it). No context:
#
#   docker build -t ibr-redis:latest - < deploy/redis.Dockerfile
#
# A file of its own, not a target of deploy/Dockerfile: the classic builder (Docker
# without BuildKit) builds every stage before the target it is asked for, so a `redis`
# target there would compile ibr first, and one placed first would be built into
# every ibr image.
#
# The directory is soft state: the trackers keep none on disk either (README, "The P2P
# service"): when Redis restarts empty, the origin republishes and the peers announce
# again within a few announce intervals. So no snapshots, no append-only file.
# The stack runs it with a password (--requirepass from the `scene` job's
# /tls/redis/password); the default command below, with none and protected mode off,
# is for a Redis that only trusted processes can reach.
FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends redis-server \
 && apt-get clean && rm -rf /var/lib/apt/lists/*
USER redis
WORKDIR /var/lib/redis
EXPOSE 6379
ENTRYPOINT ["redis-server"]
CMD ["--bind", "0.0.0.0", "--port", "6379", "--protected-mode", "no", "--save", "", \
     "--appendonly", "no"]
