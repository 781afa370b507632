# HNE Lab in containers. For now the one service is a local evolution; the API, the database and
# the RQ workers join it in their own issues. Results land in ./data on the host.
services:
  evolve:
    build: .
    command: ["evolve", "--preset", "cartpole-quick", "--out", "/data/runs/cartpole-quick"]
    volumes:
      - ./data:/data
