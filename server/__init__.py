"""The FastAPI gateway (POST /reach, the WebSocket event stream, job store, orchestrator).

Built by the service issue; nothing is served yet.
"""
