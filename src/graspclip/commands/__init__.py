"""One module per `graspclip` sub-command: NAME, HELP, configure(parser), run(args).

Handlers import the library lazily so that `graspclip --help` does not load torch.
"""

COMMAND_MODULES = ("data", "train", "eval", "predict", "benchmark", "sim", "serve", "annotate", "export")


def key_value(text: str) -> tuple[str, object]:
    """argparse type of a ``KEY=VALUE`` option (``--encoder-option``): the value parsed as JSON
    when it is JSON (numbers, booleans), else kept as the string."""
    import argparse
    import json

    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value
