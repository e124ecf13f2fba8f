"""``fieldant serve``: the API token, then uvicorn with the app."""

from __future__ import annotations

import logging
import secrets
import sys

import uvicorn

from app.config import Settings, get_settings


class TokenError(Exception):
    """The API token cannot be used: the server must not start (auth would fall open)."""


def ensure_token(settings: Settings) -> Settings:
    """With auth on and no token configured, use (or create) ``data_dir/api-token``.

    Raises
    ------
    TokenError
        If the token (setting or file) is empty or the file cannot be read.
    """
    if not settings.auth:
        return settings
    if settings.api_token is not None:
        if not settings.api_token.strip():
            raise TokenError("FIELDANT_API_TOKEN is empty: set a token or unset the variable")
        return settings
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    path = settings.token_file
    if not path.exists():
        path.write_text(secrets.token_urlsafe(24) + "\n")
        path.chmod(0o600)
    try:
        token = path.read_text().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise TokenError(f"cannot read the API token file {path}: {exc}") from None
    if not token:
        raise TokenError(
            f"the API token file {path} is empty: write a token into it, or delete it to "
            "have one generated"
        )
    return settings.model_copy(update={"api_token": token})


def serve(*, host: str, port: int) -> int:
    from app.main import create_app

    settings = ensure_token(get_settings())
    logging.basicConfig(
        level=settings.log_level.upper(), format="%(levelname)s %(name)s: %(message)s"
    )
    if settings.auth:
        sys.stderr.write(
            f"FieldAnt on http://{host}:{port}/ - write requests need the API token in "
            f"{settings.token_file.resolve()}\n"
        )
    uvicorn.run(create_app(settings), host=host, port=port, log_level=settings.log_level)
    return 0
