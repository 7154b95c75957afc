"""Versioned static files: immutable, cached for a year, gzip when the client takes it."""

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from app.assets import assets

router = APIRouter(tags=["static"], include_in_schema=False)

YEAR = 365 * 24 * 3600


@router.get("/static/{path:path}")
def static_file(path: str, request: Request) -> Response:
    asset = assets.find(path)
    if asset is None:
        raise HTTPException(404, detail=f"no static file {path!r}")
    headers = {"Cache-Control": f"public, max-age={YEAR}, immutable",
               "ETag": f'"{asset.digest}"', "Vary": "Accept-Encoding"}
    if request.headers.get("if-none-match") == headers["ETag"]:
        return Response(status_code=304, headers=headers)
    if "gzip" in request.headers.get("accept-encoding", ""):
        headers["Content-Encoding"] = "gzip"
        return Response(asset.gzipped, media_type=asset.media_type, headers=headers)
    return Response(asset.body, media_type=asset.media_type, headers=headers)
