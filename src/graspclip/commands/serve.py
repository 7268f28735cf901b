"""`graspclip serve`: grasp predictions over HTTP, with a web page to try them (docs/serving.md)."""

from __future__ import annotations

NAME = "serve"
HELP = "Serve grasp predictions over HTTP with a web page to try them."

DEFAULT_HOST = "127.0.0.1"  # no authentication: not on the network unless the operator says so
DEFAULT_PORT = 8000


def configure(parser) -> None:
    from ..serve.limits import DEFAULT_QUEUE_SIZE, DEFAULT_TIMEOUT_S, default_workers

    parser.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST}; "
                                                             "0.0.0.0 exposes the unauthenticated API)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"default {DEFAULT_PORT}")
    parser.add_argument("--workers", type=int, default=default_workers(),
                        help="inference workers, each with its own copy of the model "
                             "(default: one per core, at most 4)")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                        help=f"seconds per request, from its headers to its answer: a body not received by "
                             f"then gets a 408, an answer not ready a 504 (default {DEFAULT_TIMEOUT_S:g})")
    parser.add_argument("--queue", type=int, default=DEFAULT_QUEUE_SIZE,
                        help=f"requests that may wait for a worker before a 503 (default {DEFAULT_QUEUE_SIZE})")
    parser.add_argument("--second-look", dest="second_look", action="store_true",
                        help="rerank the model's top candidates by its second look (its second_look.json, "
                             "from `graspclip second-look`; slower)")


def run(args) -> int:
    from ..errors import GraspclipError

    if args.workers < 1:
        raise GraspclipError(f"--workers must be >= 1, got {args.workers}")
    if not args.timeout > 0:
        raise GraspclipError(f"--timeout must be > 0, got {args.timeout:g}")
    if args.queue < 1:
        raise GraspclipError(f"--queue must be >= 1, got {args.queue}")
    if not 0 < args.port < 65536:
        raise GraspclipError(f"--port must be in 1..65535, got {args.port}")
    try:
        import uvicorn
    except ImportError:
        raise GraspclipError("`graspclip serve` needs FastAPI and uvicorn: pip install 'graspclip[serve]'") from None
    from ..serve.app import create_app
    from ..serve.inference import configure_threads, load_models
    from ..serve.limits import ServeLimits
    from ..serve.server import http_protocol

    from ..models.serialization import check_saved_model

    check_saved_model(args.model)  # a bad model directory is named before the slow load
    look = None
    if args.second_look:  # small, and a missing one is named before the slow load
        from ..models.second_look import SecondLook

        look = SecondLook.from_pretrained(args.model)
    threads = configure_threads(args.workers)
    models = load_models(args.model, args.workers)
    app = create_app(models, ServeLimits(timeout_s=args.timeout, queue_size=args.queue), threads_per_worker=threads,
                     look=look)
    print(f"graspclip serve: {args.workers} worker(s) x {threads} thread(s), model {args.model or '(shipped)'}"
          f"{' with its second look' if look is not None else ''}, http://{args.host}:{args.port}/", flush=True)
    # One uvicorn process: the workers are threads inside it, so they share the loaded pool.
    # http_protocol: uvicorn's own, answering malformed HTTP in the service's JSON error shape.
    uvicorn.run(app, host=args.host, port=args.port, log_level="info", timeout_graceful_shutdown=5,
                http=http_protocol())
    return 0
