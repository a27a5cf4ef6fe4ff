"""The API port's pages: the landing page, its static files and the offline API docs.

Swagger UI and ReDoc load their assets from fastapi-offline's package, served as a fixed
set of files (no path from a request reaches the disk), under a policy that lets the
pages ask no one else.
"""

from __future__ import annotations

from pathlib import Path

import fastapi_offline
from fastapi import APIRouter, HTTPException
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, Response

from ..resources import STATIC

DOCS_ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
REDOC_LOGO = b"https://cdn.redoc.ly/redoc/logo-mini.svg"
# The docs pages load only what this server serves (no CDN, no online validator).
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
            "img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; connect-src 'self'")


def router() -> APIRouter:
    """/, /favicon.ico, /static/{name}, /docs, /redoc and /docs-assets/{name}."""
    router = APIRouter()
    # package, served as a fixed set of files (no path from a request reaches the disk).
    docs_assets = {p.name: p for p in DOCS_ASSETS.iterdir() if p.is_file()}
    static_files = {p.name: p for p in STATIC.iterdir() if p.is_file()}
    # ReDoc's footer shows Redocly's logo from their CDN: point it at nothing instead
    # (an image that fails to load is not shown), so the page asks no one else.
    redoc_js = (DOCS_ASSETS / "redoc.standalone.js").read_bytes().replace(REDOC_LOGO, b"data:,")

    @router.get("/docs-assets/{name}", include_in_schema=False)
    def docs_asset(name: str):
        """A Swagger UI or ReDoc asset, by name from a fixed set."""
        if name not in docs_assets:
            raise HTTPException(404, "not found")
        if name == "redoc.standalone.js":
            return Response(redoc_js, media_type="application/javascript")
        return FileResponse(docs_assets[name])

    @router.get("/docs", include_in_schema=False)
    def docs():
        """Swagger UI, every asset from this server."""
        page = get_swagger_ui_html(openapi_url="/openapi.json", title="yanksim API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/favicon.ico",
                                   swagger_ui_parameters={"validatorUrl": None})
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page

    @router.get("/redoc", include_in_schema=False)
    def redoc():
        """ReDoc, every asset from this server (its bundle's CDN logo taken out)."""
        page = get_redoc_html(openapi_url="/openapi.json", title="yanksim API",
                              redoc_js_url="/docs-assets/redoc.standalone.js",
                              redoc_favicon_url="/favicon.ico", with_google_fonts=False)
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page

    @router.get("/", include_in_schema=False)
    def index():
        """The landing page: the header and the 3D viewer in an iframe."""
        return FileResponse(STATIC / "index.html")

    @router.get("/favicon.ico", include_in_schema=False)
    def favicon():
        """The site icon (browsers ask for it on every page)."""
        return FileResponse(STATIC / "favicon.ico", media_type="image/x-icon")

    @router.get("/static/{name}", include_in_schema=False)
    def static(name: str):
        """A file of static/, by name from a fixed set: no path ever reaches the disk."""
        if name not in static_files:
            raise HTTPException(404, "not found")
        return FileResponse(static_files[name])

    return router
