"""The FastAPI mission service."""
