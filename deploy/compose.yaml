# The coordinator (with its embedded router) as a container: `docker compose -f
# deploy/compose.yaml up -d` from the repository root, after
#   cairn-coordinator fleet-init --fleet site1 --robots 3 --out deploy/fleet --endpoint tcp/HOST:7447
# wrote the fleet's users, access control and configs into deploy/fleet. The robots' agents run on
# the robots (deploy/systemd/cairn-agent@.service). Checked by tests/tests/deploy.rs.
name: cairn
services:
  coordinator:
    build:
      context: ..
      dockerfile: deploy/oci/Containerfile
    image: cairn-coordinator:latest
    # Inside the container the router listens on every interface; the robots connect to the
    # host's address that fleet-init's --endpoint named.
    command: ["run", "--config", "/etc/cairn/coordinator.toml", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "7447:7447/tcp"
    volumes:
      - ./fleet:/etc/cairn:ro
      - cairn-state:/var/lib/cairn
    stop_signal: SIGINT
    stop_grace_period: 15s
    restart: unless-stopped
volumes:
  cairn-state: {}
