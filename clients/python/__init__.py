"""The Python client of the HyReach gateway: `HyReachClient` (sync) and `AsyncHyReachClient`
(asyncio), over httpx and websockets."""

from clients.python.client import (
    AsyncHyReachClient,
    GatewayError,
    HyReachClient,
    ReachJob,
)

__all__ = ["AsyncHyReachClient", "GatewayError", "HyReachClient", "ReachJob"]
