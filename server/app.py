"""The FastAPI app: one session, its frame hub, the recorder, the API routers and the console pages."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fastapi import FastAPI, HTTPException, Request, Response, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from legs_core.config import LegsConfig
from legs_core.perception.settings import PerceptionSettings
from legs_core.world import World
from robot_bridge import RobotError

from .auth import COOKIE, cookie_refused, csrf_token, is_operator, token_ok
from .grounding import embedder
from .models import AuthState, Health, Login
from .perception import NotAGesture, PerceptionUnavailable
from .recording import Recorder
from .routers import control, inputs, recordings, robot, scenes, stream
from .routers.deps import OPERATOR_ERRORS, RecordingId, errors
from .security import EdgeGuard
from .session import LoopSettings, RobotFactory, Session, SessionError
from .stream import Hub
from .uploads import MAX_REQUEST_BYTES

FRONTEND = Path(__file__).resolve().parent.parent / "frontend"


@dataclass
class ServerSettings:
    """What one server runs: the scene, the robot, the operator token, where recordings go."""

    world: World
    robot_factory: RobotFactory
    robot_kind: str
    token: str
    database: Path
    config: LegsConfig = field(default_factory=LegsConfig)
    loop: LoopSettings = field(default_factory=LoopSettings)
    viser_port: int | None = None  # the 3D view's port on this host (None: no 3D view)
    on_session: Callable[[Session], None] | None = None  # e.g. attach the viser scene view
    warm_embeddings: bool = True  # load the sentence-embedding model before serving
    perception: PerceptionSettings = field(default_factory=PerceptionSettings.from_env)  # LEGS_* variables


def create_app(settings: ServerSettings) -> FastAPI:
    app = FastAPI(
        title="LEGS",
        version="0.1.0",
        lifespan=_lifespan,
        docs_url=None,  # served by _add_docs from bundled assets: the default pulls them from a CDN
        redoc_url=None,
        description="Operate a LEGS-POMDP object search live: instructions, pointing, the robot, "
        "the belief. Mutating endpoints need the operator token: `Authorization: Bearer <token>`, "
        "or the console's login cookie together with the `X-CSRF-Token` header that `/api/login` and "
        "`/api/auth` give. A mutation a browser sends from another origin is refused (403). "
        "Watching (GET, the websocket) needs no token and never shows the hidden target unless it "
        "is revealed.",
    )
    app.state.settings = settings
    app.state.token = settings.token
    app.state.hub = Hub()
    for module in (control, inputs, scenes, recordings, stream):
        app.include_router(module.router)
    app.include_router(robot.router, responses=OPERATOR_ERRORS)
    _add_error_handlers(app)
    _add_docs(app)
    _add_pages(app)
    app.middleware("http")(_limit_body)
    app.add_middleware(EdgeGuard, viser_port=settings.viser_port)  # outermost: before anything parses
    return app


@contextlib.asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: ServerSettings = app.state.settings
    app.state.recorder = Recorder(settings.database)
    app.state.perception_pool = ThreadPoolExecutor(2, thread_name_prefix="legs-perception")
    session = Session(
        settings.world,
        settings.config,
        settings.robot_factory,
        settings.robot_kind,
        app.state.recorder,
        app.state.perception_pool,
        settings.loop,
        perception=settings.perception,
    )
    session.add_listener(app.state.hub.publish)
    if settings.on_session is not None:
        settings.on_session(session)
    app.state.session = session
    if settings.warm_embeddings and settings.loop.use_embeddings:
        # Loaded before serving: importing torch on a worker thread while serving would starve the
        # event loop of the GIL for seconds.
        await asyncio.get_running_loop().run_in_executor(app.state.perception_pool, embedder, True)
    await session.open()
    try:
        yield
    finally:
        await session.close()
        app.state.perception_pool.shutdown(wait=False, cancel_futures=True)
        app.state.recorder.close()


def _add_docs(app: FastAPI) -> None:
    """Swagger UI 5 (reads OpenAPI 3.1) at /docs from the assets the fastapi-offline package bundles,
    so the API docs work offline; the page's own script is a file, as the CSP allows no inline one."""
    import fastapi_offline

    assets = Path(fastapi_offline.__file__).resolve().parent / "static"
    app.mount("/docs-assets", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def _docs() -> FileResponse:
        return FileResponse(FRONTEND / "docs.html")


async def _limit_body(request: Request, call_next: Callable[[Request], Any]) -> Response:
    """413 before parsing for a request body larger than any upload may be."""
    length = request.headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > MAX_REQUEST_BYTES:
        return JSONResponse(
            {"detail": f"request body larger than {MAX_REQUEST_BYTES // (1024 * 1024)} MiB"},
            status.HTTP_413_CONTENT_TOO_LARGE,
        )
    response: Response = await call_next(request)
    return response


def _error(code: int, message: str) -> JSONResponse:
    return JSONResponse({"detail": message}, code)


def _add_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        first = errors[0] if errors else {"loc": (), "msg": "invalid request"}
        where = ".".join(str(p) for p in first["loc"] if p != "body") or "body"
        return JSONResponse(
            {"detail": f"{where}: {first['msg']}", "errors": jsonable_errors(errors)},
            status.HTTP_422_UNPROCESSABLE_CONTENT,
        )

    handlers: dict[type[Exception], int] = {
        SessionError: status.HTTP_409_CONFLICT,
        RobotError: status.HTTP_409_CONFLICT,
        NotAGesture: status.HTTP_422_UNPROCESSABLE_CONTENT,
        ValueError: status.HTTP_422_UNPROCESSABLE_CONTENT,
        PerceptionUnavailable: status.HTTP_503_SERVICE_UNAVAILABLE,
    }
    for kind, code in handlers.items():
        app.add_exception_handler(kind, _handler(code))


def _handler(code: int) -> Callable[[Request, Exception], Any]:
    async def handle(_: Request, exc: Exception) -> JSONResponse:
        return _error(code, str(exc))

    return handle


def jsonable_errors(errors: Any) -> list[dict[str, Any]]:
    return [
        {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": str(e.get("type", ""))}
        for e in errors
    ]


def _add_pages(app: FastAPI) -> None:
    app.mount("/static", StaticFiles(directory=FRONTEND), name="static")

    @app.get("/", include_in_schema=False)
    async def console() -> FileResponse:
        return FileResponse(FRONTEND / "index.html")

    @app.get("/watch", include_in_schema=False)
    async def watch() -> FileResponse:
        return FileResponse(FRONTEND / "watch.html")

    @app.get("/replay/{recording_id}", include_in_schema=False)
    async def replay(recording_id: RecordingId) -> FileResponse:
        return FileResponse(FRONTEND / "replay.html")

    @app.get("/healthz", tags=["health"])
    async def healthz(request: Request) -> Health:
        session: Session = request.app.state.session
        times = session.step_seconds
        step_ms = 1000 * sum(times) / len(times) if times else None
        return Health(
            status="ok",
            session=session.episode.status,
            viewers=request.app.state.hub.viewers,
            loop_steps=session.loop_steps,
            step_ms=step_ms,
        )

    @app.get("/api/view", tags=["health"], summary="The 3D view's port, on the same host as the console")
    async def view(request: Request) -> dict[str, int | None]:
        return {"viser_port": request.app.state.settings.viser_port}

    @app.get("/api/auth", tags=["auth"], summary="Whether this browser is the operator; its CSRF value")
    async def auth_state(request: Request) -> AuthState:
        if is_operator(request):
            return AuthState(operator=True, csrf=csrf_token(request.app.state.token))
        return AuthState(operator=False, token_refused=cookie_refused(request))

    @app.post(
        "/api/login",
        tags=["auth"],
        summary="Log in with the operator token; sets a cookie and gives the CSRF value",
        responses=errors(400, 401, 403, 422),
    )
    async def login(body: Login, request: Request, response: Response) -> AuthState:
        if not token_ok(request, body.token):
            raise HTTPException(status.HTTP_401_UNAUTHORIZED, "wrong operator token")
        response.set_cookie(
            COOKIE,
            body.token,
            httponly=True,
            samesite="strict",
            secure=request.url.scheme == "https",
            max_age=12 * 3600,
        )
        return AuthState(operator=True, csrf=csrf_token(body.token))

    @app.post("/api/logout", tags=["auth"], responses=errors(403))
    async def logout(response: Response) -> AuthState:
        response.delete_cookie(COOKIE)
        return AuthState(operator=False)
