"""The zenoh runtime every worker and client shares: session settings, a worker node that
serves verbs and announces itself by liveliness, and a client that finds live workers of a kind
and fails over between them. The topics are written down in docs/ZENOH.md."""

from workers.runtime.client import RemoteError, WorkerClient, WorkerUnavailableError
from workers.runtime.node import WorkerNode
from workers.runtime.session import ZenohSettings, open_session

__all__ = [
    "RemoteError",
    "WorkerClient",
    "WorkerNode",
    "WorkerUnavailableError",
    "ZenohSettings",
    "open_session",
]
