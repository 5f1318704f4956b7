"""`python -m server [--host H] [--port P]`: the gateway under uvicorn (`server_config`: a
half-sent request is dropped), settings from the environment (HYREACH_API_KEY is required).
Logs: JSON lines (`workers.runtime.logs`), to `$HYREACH_LOG_DIR/gateway.jsonl` when set."""

from __future__ import annotations

import argparse
import sys

import uvicorn

from server.app import create_app
from server.limits import server_config
from server.settings import GatewaySettings
from workers.runtime.logs import configure_logging


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m server")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    args = p.parse_args(argv)
    configure_logging("gateway")
    settings = GatewaySettings()
    server = uvicorn.Server(server_config(create_app(settings), settings, args.host, args.port))
    server.run()
    if not server.started:  # as uvicorn.run: the port taken, the lifespan failed
        sys.exit(3)


if __name__ == "__main__":
    main()
