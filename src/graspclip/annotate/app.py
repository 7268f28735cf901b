"""`graspclip annotate DIR`: a small web page to draw, adjust and task-label grasp rectangles.

FastAPI serves one static page (``static/``: plain HTML, CSS and JS, no build step) and a JSON
API over :class:`AnnotationSession`. Images are addressed by scene index; the page's own files
come from a fixed list read at start-up, so no client-supplied path is ever opened.

    GET    /                                   the page
    GET    /static/{annotate.js|annotate.css}
    GET    /api/info                           scene count, ontology tasks / parts / categories
    GET    /api/scenes/{i}                     objects and grasp records of scene i
    GET    /api/scenes/{i}/image               its rgb.png
    POST   /api/scenes/{i}/grasps              {object, rect, [negative, part, tasks]} -> record
    PUT    /api/scenes/{i}/grasps/{id}         any of those fields -> record
    DELETE /api/scenes/{i}/grasps/{id}
    PUT    /api/scenes/{i}/objects/{k}         {category}
"""

from __future__ import annotations

import os
from importlib import resources

from ..errors import GraspclipError
from .session import AnnotationSession, NotFound

DEFAULT_HOST = "127.0.0.1"  # a local tool without authentication: not on the network by default
DEFAULT_PORT = 8765
PAGE = "index.html"
ASSETS = {"annotate.js": "text/javascript", "annotate.css": "text/css"}


def _static() -> dict[str, bytes]:
    folder = resources.files("graspclip.annotate") / "static"
    try:
        return {name: (folder / name).read_bytes() for name in (PAGE, *ASSETS)}
    except (FileNotFoundError, OSError) as exc:
        raise GraspclipError(f"the annotation page is missing from this installation ({exc}); "
                             "reinstall graspclip") from None


def create_app(root: str | os.PathLike):
    try:
        from fastapi import Body, FastAPI, HTTPException
        from fastapi.responses import HTMLResponse, Response
    except ImportError:
        raise GraspclipError("`graspclip annotate` needs FastAPI and uvicorn: pip install 'graspclip[serve]'") from None

    session = AnnotationSession(root)
    files = _static()
    app = FastAPI(title="graspclip annotate", docs_url=None, redoc_url=None, openapi_url=None)

    def call(fn, *args):
        try:
            return fn(*args)
        except NotFound as exc:
            raise HTTPException(404, str(exc)) from None
        except GraspclipError as exc:
            raise HTTPException(400, str(exc)) from None

    @app.get("/", response_class=HTMLResponse)
    def page():
        return HTMLResponse(files[PAGE], headers={"Cache-Control": "no-store"})

    @app.get("/static/{name}")
    def asset(name: str):
        if name not in ASSETS:
            raise HTTPException(404, "no such file")
        return Response(files[name], media_type=ASSETS[name], headers={"Cache-Control": "no-store"})

    @app.get("/api/info")
    def info():
        return session.info()

    @app.get("/api/scenes/{index}")
    def scene(index: int):
        return call(session.scene, index)

    @app.get("/api/scenes/{index}/image")
    def image(index: int):
        return Response(call(session.image, index), media_type="image/png")

    @app.post("/api/scenes/{index}/grasps")
    def add(index: int, payload=Body(...)):
        return call(session.add_grasp, index, payload)

    @app.put("/api/scenes/{index}/grasps/{gid}")
    def update(index: int, gid: int, payload=Body(...)):
        return call(session.update_grasp, index, gid, payload)

    @app.delete("/api/scenes/{index}/grasps/{gid}", status_code=204)
    def delete(index: int, gid: int):
        call(session.delete_grasp, index, gid)
        return Response(status_code=204)

    @app.put("/api/scenes/{index}/objects/{obj}")
    def category(index: int, obj: int, payload=Body(...)):
        if not isinstance(payload, dict) or set(payload) != {"category"}:
            raise HTTPException(400, "expected {\"category\": name}")
        return call(session.set_category, index, obj, payload["category"])

    return app


def serve(root: str | os.PathLike, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
    try:
        import uvicorn
    except ImportError:
        raise GraspclipError("`graspclip annotate` needs FastAPI and uvicorn: pip install 'graspclip[serve]'") from None
    app = create_app(root)
    print(f"annotating {root} at http://{host}:{port}/ (Ctrl-C to stop; every change is saved as it is made)")
    uvicorn.run(app, host=host, port=port, log_level="warning")
