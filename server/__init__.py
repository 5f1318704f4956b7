"""The FastAPI gateway (POST /reach, the WebSocket event stream, job store, orchestrator).

`server.app.create_app` builds the app; `python -m server` runs it with uvicorn.
"""
