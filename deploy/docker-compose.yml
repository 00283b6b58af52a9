# A swarm on one host: a tracker, an origin with the whole corridor scene, three peers
# with a shard each (every image on two shards), and a viewer that flies the thesis's
# walk through them and exits.
#
#   deploy/build-base-image.sh            # only where no registry serves debian:bookworm
#   docker compose -f deploy/docker-compose.yml up --build -d    # returns once the swarm is up
#   docker compose -f deploy/docker-compose.yml logs -f viewer   # the walk, until it exits
#   docker compose -f deploy/docker-compose.yml run --rm viewer  # fly again
#   docker compose -f deploy/docker-compose.yml down -v          # stop, drop the scene volume
#
# (docker-compose 1.29 reads this file too. Not `up --exit-code-from viewer`: it stops
# everything as soon as the one-shot `scene` service exits.) The viewer writes into ./out
# beside this file (deploy/out/, or $IBR_OUT); it runs as $IBR_USER (default 0:0, root,
# so that a directory docker creates for the bind mount is writable; give
# IBR_USER=$(id -u):$(id -g) after `mkdir -p deploy/out` to own the files). Everything
# else runs as the image's unprivileged user `ibr`. The tracker (7700) and the origin
# (7701) are published on 127.0.0.1 only, for grpcurl and `ibr health` from the host;
# IBR_TRACKER_PORT and IBR_ORIGIN_PORT move them (empty: any free port). The peers
# advertise their service names, so only containers on this project's network can fetch
# from them.
#
# Everything runs over mutual TLS (docs/security.md, "Trust model"): the `scene` service also
# creates the swarm's CA and one identity per service (/tls/NAME: ca.crt, node.crt,
# node.key) in the named volume `tls`, once; each service mounts it read-only and runs
# with --tls /tls/NAME. From the host, use /tls/viewer's files with grpcurl -cacert
# -cert -key (`docker compose cp`), or `docker compose exec`.
#
# The scene lives in the named volume `scenes`: the one-shot `scene` service writes it
# once (synth, depth, then shard) and leaves it in place on later runs; `down -v` drops it.
# Two images from one Dockerfile: the daemons (tracker, origin, peers) run ibr-node
# (`ibrd`, no OpenCV), the scene tools and the viewer ibr-viewer (`ibr`). `build scene
# tracker` builds both (their build stage once); `build` alone builds each service's
# image, from cache after the first.

x-build: &build
  context: ..
  dockerfile: deploy/Dockerfile

x-node: &node
  image: ibr-node:latest
  build:
    <<: *build
    target: node
  volumes:
    - scenes:/data:ro
    - tls:/tls:ro
  restart: "no"

x-viewer: &viewer
  image: ibr-viewer:latest
  build:
    <<: *build
    target: viewer
  volumes:
    - scenes:/data:ro
    - tls:/tls:ro
  restart: "no"

# grpc.health.v1 through the binary itself (exit 0 when SERVING).
x-health: &health
  interval: 2s
  timeout: 3s
  retries: 15
  start_period: 5s

services:
  scene:
    <<: *viewer
    volumes:
      - scenes:/data
      - tls:/tls
    entrypoint: ["/bin/sh", "-ec"]
    command:
      - |
        if ! [ -f /tls/viewer/node.crt ]; then
          ibr swarm init --out /tls/ca
          ibr swarm issue --ca /tls/ca --role tracker --name tracker --dns tracker --dns localhost --ip 127.0.0.1 --out /tls/tracker
          ibr swarm issue --ca /tls/ca --role origin --name origin --dns origin --dns localhost --ip 127.0.0.1 --out /tls/origin
          for p in peer0 peer1 peer2; do
            ibr swarm issue --ca /tls/ca --role peer --name $$p --dns localhost --ip 127.0.0.1 --out /tls/$$p
          done
          ibr swarm issue --ca /tls/ca --role viewer --name viewer --out /tls/viewer
          chmod 0755 /tls/*/ && rm /tls/ca/ca.key  # no node needs the CA's key
        fi
        if [ -f /data/scene/scene.json ] && [ -f /data/shards/shard-2/scene.json ]; then
          echo "scene: /data/scene and /data/shards already there, kept"
          exit 0
        fi
        ibr scene synth --preset corridor --width 320 --height 240 --out /data/scene --force
        ibr scene depth /data/scene
        ibr scene shard /data/scene --peers 3 --replication 2 --out /data/shards --force

  tracker:
    <<: *node
    volumes:
      - tls:/tls:ro
    command: ["--tls", "/tls/tracker", "tracker", "--listen", "0.0.0.0:7700"]
    # Its identity is written by `scene`.
    depends_on:
      scene:
        condition: service_completed_successfully
    ports:
      - "127.0.0.1:${IBR_TRACKER_PORT-7700}:7700"
    healthcheck:
      <<: *health
      test: ["CMD", "ibrd", "--tls", "/tls/tracker", "health", "--timeout-ms", "1000",
             "127.0.0.1:7700"]

  origin:
    <<: *node
    hostname: origin
    command: ["--tls", "/tls/origin", "peer", "--listen", "0.0.0.0:7701", "--advertise", "origin",
              "--tracker", "tracker:7700", "--scene", "/data/scene", "--origin",
              "--peer-id", "origin"]
    ports:
      - "127.0.0.1:${IBR_ORIGIN_PORT-7701}:7701"
    depends_on: &after-scene-and-tracker
      scene:
        condition: service_completed_successfully
      tracker:
        condition: service_healthy
    healthcheck: &peer-health
      <<: *health
      test: ["CMD", "sh", "-c", "ibrd --tls /tls/$$(cat /etc/hostname) health --timeout-ms 1000 127.0.0.1:7701"]

  peer0:
    <<: *node
    hostname: peer0
    command: ["--tls", "/tls/peer0", "peer", "--listen", "0.0.0.0:7701", "--advertise", "peer0",
              "--tracker", "tracker:7700", "--scene", "/data/shards/shard-0",
              "--peer-id", "peer0"]
    depends_on: &after-origin
      origin:
        condition: service_healthy
    healthcheck: *peer-health

  peer1:
    <<: *node
    hostname: peer1
    command: ["--tls", "/tls/peer1", "peer", "--listen", "0.0.0.0:7701", "--advertise", "peer1",
              "--tracker", "tracker:7700", "--scene", "/data/shards/shard-1",
              "--peer-id", "peer1"]
    depends_on: *after-origin
    healthcheck: *peer-health

  peer2:
    <<: *node
    hostname: peer2
    command: ["--tls", "/tls/peer2", "peer", "--listen", "0.0.0.0:7701", "--advertise", "peer2",
              "--tracker", "tracker:7700", "--scene", "/data/shards/shard-2",
              "--peer-id", "peer2"]
    depends_on: *after-origin
    healthcheck: *peer-health

  # IBR_VIEWER_COMMAND replaces the arguments of `ibr` (split like a shell would), e.g.
  # IBR_VIEWER_COMMAND="--tls /tls/viewer fetch --tracker tracker:7700 --scene-name corridor --all --out /out/fetched".
  viewer:
    <<: *viewer
    user: "${IBR_USER:-0:0}"
    command: ${IBR_VIEWER_COMMAND:---tls /tls/viewer view --tracker tracker:7700 --scene-name corridor --walk seed --listen 0.0.0.0:7702 --advertise viewer --out /out/view}
    volumes:
      - "${IBR_OUT:-./out}:/out"
      - tls:/tls:ro
    depends_on:
      tracker:
        condition: service_healthy
      origin:
        condition: service_healthy
      peer0:
        condition: service_healthy
      peer1:
        condition: service_healthy
      peer2:
        condition: service_healthy

volumes:
  scenes:
  tls:
