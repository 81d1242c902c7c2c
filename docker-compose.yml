# The mission service and a swarm of two vehicles on a private network.
#
#   docker compose up --build             service + 2 built-in stub vehicles (profile "stubs",
#                                         the default set in .env)
#   docker compose --profile sitl up      service + 2 ArduPilot SITL copters instead
#
# The dashboard is at http://127.0.0.1:8000/ (published on loopback only); the token is
# $SWARM_ISAC_API_TOKEN or the one the service prints on its first start (kept in the
# swarm-data volume). Fly the stubs with
#   {"policy": "hover-zf", "vehicles": ["udpout:stub-1:14550", "udpout:stub-2:14550"]}
# and the SITL copters with
#   {"policy": "hover-zf", "vehicles": ["tcp:sitl-1:5760", "tcp:sitl-2:5760"]}

x-stub: &stub
  image: swarm-isac:latest
  profiles: ["stubs"]
  networks: [vehicles]
  restart: unless-stopped

x-sitl: &sitl
  # Any ArduCopter SITL image whose entry point takes sim_vehicle/arducopter options.
  image: ${ARDUPILOT_SITL_IMAGE:-radarku/ardupilot-sitl}
  profiles: ["sitl"]
  networks: [vehicles]
  restart: unless-stopped

services:
  api:
    build: .
    image: swarm-isac:latest
    environment:
      SWARM_ISAC_API_TOKEN: ${SWARM_ISAC_API_TOKEN:-}
      SWARM_ISAC_DATABASE_URL: ${SWARM_ISAC_DATABASE_URL:-}
      SWARM_ISAC_SHUTDOWN_TIMEOUT_S: "30"
    # `docker compose stop` sends SIGTERM, then kills after stop_grace_period (10 s unless
    # set). The service aborts its flying missions and waits up to
    # SWARM_ISAC_SHUTDOWN_TIMEOUT_S for their vehicles to land: give it that and 10 s more.
    stop_grace_period: 40s
    volumes:
      - swarm-data:/data
    ports:
      - "127.0.0.1:8000:8000"
    networks: [vehicles, operators]
    healthcheck:
      test: ["CMD", "python", "-c",
             "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/healthz')"]
      interval: 10s
      timeout: 3s
      retries: 5

  # Built-in stub vehicles, one container each, standing where StubSwarm(2) puts them:
  # 20 m west of the BS, 5 m north and south (the BS is at ArduPilot SITL's home, CMAC).
  stub-1:
    <<: *stub
    command: ["python", "-m", "sim", "--system-id", "1", "--host", "0.0.0.0",
              "--port", "14550", "--origin=-35.363215937,149.165009957,584.000033"]
  stub-2:
    <<: *stub
    command: ["python", "-m", "sim", "--system-id", "2", "--host", "0.0.0.0",
              "--port", "14550", "--origin=-35.363306062,149.165009957,584.000033"]

  # ArduPilot SITL copters (profile "sitl"), MAVLink on TCP 5760 each.
  sitl-1:
    <<: *sitl
    command: ["--model", "quad", "--instance", "0", "--sysid", "1",
              "--home", "-35.363215937,149.165009957,584,0"]
  sitl-2:
    <<: *sitl
    command: ["--model", "quad", "--instance", "0", "--sysid", "2",
              "--home", "-35.363306062,149.165009957,584,0"]

networks:
  vehicles:
    internal: true   # the vehicles reach only the service, never the outside
  operators: {}

volumes:
  swarm-data: {}
