"""The LEGS live dashboard: FastAPI service, session loop, websocket stream, viser view, recording."""
