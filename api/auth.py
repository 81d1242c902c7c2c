"""Bearer-token authentication: one token per service, compared in constant time.

The token comes from ``SWARM_ISAC_API_TOKEN`` or from ``DATA_DIR/api-token`` (0600), which is
generated on the first start. HTTP clients send ``Authorization: Bearer TOKEN``; WebSocket
clients (browsers cannot set headers there) may send ``?token=TOKEN`` instead.
"""

from __future__ import annotations

import hmac
import os
import secrets
from pathlib import Path

from fastapi import HTTPException, Request, WebSocket, status

TOKEN_FILE = "api-token"


def load_or_create_token(data_dir: Path, env_token: str | None) -> tuple[str, bool]:
    """The service token and whether it was generated just now (then print it, once)."""
    if env_token:
        return env_token, False
    data_dir.mkdir(parents=True, exist_ok=True)
    path = data_dir / TOKEN_FILE
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        token = path.read_text().strip()
        if not token:
            msg = f"{path}: token file is empty; delete it to generate a new token"
            raise ValueError(msg) from None
        return token, False
    token = secrets.token_urlsafe(32)
    with os.fdopen(fd, "w") as handle:
        handle.write(token + "\n")
    return token, True


class TokenAuth:
    """Checks presented tokens against the service token."""

    def __init__(self, token: str) -> None:
        self._token = token.encode()

    def matches(self, candidate: str | None) -> bool:
        return candidate is not None and hmac.compare_digest(candidate.encode(), self._token)

    def require(self, request: Request) -> None:
        """FastAPI dependency: 401 unless the request carries the bearer token."""
        if not self.matches(bearer_token(request.headers.get("authorization"))):
            raise HTTPException(
                status.HTTP_401_UNAUTHORIZED,
                detail="missing or wrong bearer token (header 'Authorization: Bearer TOKEN')",
                headers={"WWW-Authenticate": "Bearer"},
            )

    def websocket_allowed(self, websocket: WebSocket) -> bool:
        """The WebSocket's token: the ``token`` query parameter or the bearer header."""
        presented = websocket.query_params.get("token") or bearer_token(
            websocket.headers.get("authorization")
        )
        return self.matches(presented)


def bearer_token(header: str | None) -> str | None:
    """``'Bearer abc'`` -> ``'abc'``; anything else -> None."""
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    return value.strip() or None if scheme.lower() == "bearer" else None
