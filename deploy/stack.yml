# The swarm of deploy/docker-compose.yml as a Docker Swarm stack: Redis, two tracker
# replicas on it behind the one service name `tracker`, the origin, three peers as one
# service (each task takes its shard and identity by its task slot), and a viewer job
# that flies the thesis's walk and exits.
#
#   deploy/build-base-image.sh                      # only where no registry serves debian:bookworm
#   docker-compose -f deploy/docker-compose.yml build scene tracker   # ibr-node, ibr-viewer
#   docker build -t ibr-redis:latest - < deploy/redis.Dockerfile
#   docker swarm init                               # once; this host is the manager
#   docker stack deploy --resolve-image never -c deploy/stack.yml ibr
#   docker service logs -f ibr_viewer               # the walk, until the job completes
#   docker service update --force ibr_viewer        # fly again (the job's next iteration)
#   docker stack rm ibr                             # leaves the jobs' exited containers:
#   docker rm $(docker ps -aq --filter name=^ibr_ --filter status=exited)
#   docker volume rm ibr_scenes ibr_tls ibr_out     # once no ibr_ container is left
#
# `docker stack deploy` builds nothing: the images must be on every node that runs their
# tasks (docs/deploy.md: a second host). `--resolve-image never` keeps it from
# asking a registry for images that only exist here.
#
# Order. A stack has no depends_on: every task starts at once. The one-shot `scene` job
# writes the swarm's CA and identities (volume `tls`) and the corridor scene with its
# shards (volume `scenes`), then /tls/ready, last; every other task waits for that file
# before it starts (`x-after-scene`). A tracker that finds no Redis, or a peer that finds
# no tracker, exits naming it and the swarm restarts it. The viewer waits until the
# tracker lists the corridor with IBR_VIEWER_PEERS live peers (default 4: the origin
# and the three peers), so that it flies through a swarm that is up.
#
# Service addresses. Every service is `endpoint_mode: dnsrr`: its name resolves to the
# addresses of its running tasks (two for `tracker`; a client's channel takes one and
# moves to the other when it goes). Not the default virtual IP: that needs IPVS in the
# kernel, which the hosts this is tested on lack (dockerd logs "Could not get ipvs family
# information from the kernel"), and so does the routing mesh: hence no published port
# either. From the host, reach the services through the attachable network, e.g.
#   docker run --rm --network ibr_default -v ibr_tls:/tls:ro ibr-node:latest \
#     --tls /tls/viewer health tracker:7700
#
# Trust, as in compose: mutual TLS everywhere, and Redis asks for a password (random,
# written by the `scene` job to /tls/redis/password) on a network of its own with the
# trackers (`store`). The two trackers share the identity
# `tracker` (its certificate names the DNS name clients dial). Peers advertise their
# overlay IP address: a fetcher checks that the holder's certificate carries the peer id
# the tracker listed, not the address (docs/security.md, "Trust model").

version: "3.9"

# grpc.health.v1 through the binary itself (exit 0 when SERVING). The start period
# covers the wait for the `scene` job (synth and depth: about a minute on 2 cores).
x-health: &health
  interval: 2s
  timeout: 3s
  retries: 15
  start_period: 5m

# Waits for the `scene` job's last step, then runs the command (an exec, so the
# daemon gets the signals).
x-after-scene: &after-scene
  entrypoint: ["/bin/sh", "-ec", 'until [ -f /tls/ready ]; do sleep 1; done; exec "$$@"',
               "after-scene"]

# Daemons restart when they exit (a tracker without Redis, a peer without a tracker).
x-restart: &restart
  condition: any
  delay: 2s

services:
  scene:
    image: ibr-viewer:latest
    volumes:
      - scenes:/data
      - tls:/tls
    entrypoint: ["/bin/sh", "-ec"]
    command:
      - |
        if ! [ -f /tls/redis/password ]; then
          mkdir -p /tls/redis
          head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > /tls/redis/password.tmp
          mv /tls/redis/password.tmp /tls/redis/password
        fi
        if ! [ -f /tls/viewer/node.crt ]; then
          ibr swarm init --out /tls/ca
          ibr swarm issue --ca /tls/ca --role tracker --name tracker --dns tracker --dns localhost --ip 127.0.0.1 --out /tls/tracker
          ibr swarm issue --ca /tls/ca --role origin --name origin --dns origin --dns localhost --ip 127.0.0.1 --out /tls/origin
          for p in peer1 peer2 peer3; do
            ibr swarm issue --ca /tls/ca --role peer --name $$p --dns localhost --ip 127.0.0.1 --out /tls/$$p
          done
          ibr swarm issue --ca /tls/ca --role viewer --name viewer --out /tls/viewer
          chmod 0755 /tls/*/ && rm /tls/ca/ca.key  # no node needs the CA's key
        fi
        if [ -f /data/scene/scene.json ] && [ -f /data/shards/shard-2/scene.json ]; then
          echo "scene: /data/scene and /data/shards already there, kept"
        else
          ibr scene synth --preset corridor --width 320 --height 240 --out /data/scene --force
          ibr scene depth /data/scene
          ibr scene shard /data/scene --peers 3 --replication 2 --out /data/shards --force
        fi
        touch /tls/ready
    deploy:
      mode: replicated-job
      restart_policy:
        condition: none

  # On the `store` network only, which the trackers join and nothing else does: the
  # viewer, the peers and whatever attaches to `default` cannot reach it. It asks for
  # the password the `scene` job wrote too (the trackers read it through
  # IBR_REDIS_PASSWORD_FILE).
  redis:
    image: ibr-redis:latest
    networks: [store]
    volumes:
      - tls:/tls:ro
    entrypoint: ["/bin/sh", "-ec", 'until [ -f /tls/redis/password ]; do sleep 1; done;
                 exec redis-server --bind 0.0.0.0 --port 6379 --requirepass "$$(cat /tls/redis/password)"
                 --save "" --appendonly no']
    healthcheck:
      <<: *health
      test: ["CMD", "sh", "-c",
             'redis-cli --no-auth-warning -a "$$(cat /tls/redis/password)" ping | grep -q PONG']
    deploy:
      endpoint_mode: dnsrr
      restart_policy: *restart

  tracker:
    <<: *after-scene
    image: ibr-node:latest
    networks: [default, store]
    volumes:
      - tls:/tls:ro
    command: ["ibrd", "--tls", "/tls/tracker", "tracker", "--listen", "0.0.0.0:7700",
              "--store", "redis://redis:6379"]
    environment:
      - IBR_REDIS_PASSWORD_FILE=/tls/redis/password
    healthcheck:
      <<: *health
      test: ["CMD", "ibrd", "--tls", "/tls/tracker", "health", "--timeout-ms", "1000",
             "127.0.0.1:7700"]
    deploy:
      replicas: 2
      endpoint_mode: dnsrr
      restart_policy: *restart

  origin:
    <<: *after-scene
    image: ibr-node:latest
    hostname: origin
    volumes:
      - scenes:/data:ro
      - tls:/tls:ro
    command: ["ibrd", "--tls", "/tls/origin", "peer", "--listen", "0.0.0.0:7701",
              "--advertise", "origin", "--tracker", "tracker:7700", "--scene", "/data/scene",
              "--origin", "--peer-id", "origin"]
    healthcheck: &peer-health
      <<: *health
      test: ["CMD", "sh", "-c", "ibrd --tls /tls/$$(cat /etc/hostname) health --timeout-ms 1000 127.0.0.1:7701"]
    deploy:
      endpoint_mode: dnsrr
      restart_policy: *restart

  # Task slot N (1..3) is peerN: its identity /tls/peerN, its hostname, and shard N-1.
  # A task that dies is replaced in the same slot, so as the same peer.
  peer:
    <<: *after-scene
    image: ibr-node:latest
    hostname: "peer{{.Task.Slot}}"
    environment:
      IBR_SLOT: "{{.Task.Slot}}"
    volumes:
      - scenes:/data:ro
      - tls:/tls:ro
    command:
      - sh
      - -ec
      - >-
        exec ibrd --tls /tls/peer$$IBR_SLOT peer --listen 0.0.0.0:7701
        --advertise "$$(hostname -i | cut -d' ' -f1)" --tracker tracker:7700
        --scene /data/shards/shard-$$((IBR_SLOT - 1)) --peer-id peer$$IBR_SLOT
    healthcheck: *peer-health
    deploy:
      replicas: 3
      endpoint_mode: dnsrr
      restart_policy: *restart

  # Each iteration of the job flies the walk into /out/view (volume `out`, replaced whole
  # by each run) and exits; a failure is final (no restart), for the job to report it.
  viewer:
    <<: *after-scene
    image: ibr-viewer:latest
    volumes:
      - tls:/tls:ro
      - out:/out
    environment:
      IBR_VIEWER_PEERS: "4"
    command:
      - sh
      - -ec
      - |
        i=0
        until ibr --tls /tls/viewer scenes --tracker tracker:7700 2>/dev/null |
            awk -v n="$$IBR_VIEWER_PEERS" '$$2 == "corridor" && $$4 >= n { ok = 1 } END { exit !ok }'; do
          i=$$((i + 1))
          if [ "$$i" -ge 300 ]; then
            echo "viewer: tracker:7700 lists no corridor with $$IBR_VIEWER_PEERS live peers after 300 s" >&2
            exit 1
          fi
          sleep 1
        done
        exec ibr --tls /tls/viewer view --tracker tracker:7700 --scene-name corridor --walk seed \
          --listen 0.0.0.0:7702 --advertise viewer --out /out/view
    deploy:
      mode: replicated-job
      endpoint_mode: dnsrr
      restart_policy:
        condition: none

networks:
  default:
    driver: overlay
    attachable: true
  # Redis and the trackers; `internal`: no route out, and not attachable from the host.
  store:
    driver: overlay
    internal: true

volumes:
  scenes:
  tls:
  out:
