"""`python -m server [--host H] [--port P]`: the gateway under uvicorn, settings from the
environment (HYREACH_API_KEY is required)."""

from __future__ import annotations

import argparse

import uvicorn

from server.app import create_app


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m server")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    args = p.parse_args(argv)
    uvicorn.run(
        create_app(), host=args.host, port=args.port, log_level="warning", ws_ping_interval=20.0
    )


if __name__ == "__main__":
    main()
