"""graspclip.serve: the HTTP service (`graspclip serve`), its web page and its limits.

    from graspclip.serve.app import create_app            # FastAPI app over a bounded worker pool
    from graspclip.serve.inference import load_models     # one model copy per worker
    from graspclip.serve.limits import ServeLimits        # every limit, as named defaults

See docs/serving.md. The robot-side client is ``graspclip.client`` (standard library only).
"""
