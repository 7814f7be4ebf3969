"""The API's documentation page, served by the gateway itself: no CDN, no inline script.

``/docs`` is Swagger UI on ``/openapi.json``. Its script, style and icon are the copies the
fastapi-offline package ships (Swagger UI 5), served under ``/docs/assets/``; the only script of
prefleet's own is ``/ui/docs.js``, which starts it. So the page works on a site without internet
access and runs under the terminal's content security policy (:mod:`services.gateway.headers`).
``/redoc`` leads there: ReDoc loads its logo from its makers' site and adds ``<style>`` elements,
which that policy refuses.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

ASSETS = "/docs/assets"
ASSETS_DIR = Path(str(files("fastapi_offline") / "static"))
TITLE = "prefleet gateway"

SWAGGER = f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{TITLE} - API</title>
<link rel="icon" href="{ASSETS}/favicon.png">
<link rel="stylesheet" href="{ASSETS}/swagger-ui.css">
</head>
<body>
<div id="swagger-ui"></div>
<script src="{ASSETS}/swagger-ui-bundle.js"></script>
<script src="/ui/docs.js"></script>
</body>
</html>
"""

router = APIRouter()


@router.get("/docs", include_in_schema=False)
def swagger() -> HTMLResponse:
    return HTMLResponse(SWAGGER, headers={"Cache-Control": "no-cache"})


@router.get("/redoc", include_in_schema=False)
def redoc() -> RedirectResponse:
    return RedirectResponse("/docs")


def assets() -> StaticFiles:
    """The documentation page's script, style and icon (mounted at :data:`ASSETS`)."""
    return StaticFiles(directory=ASSETS_DIR)
