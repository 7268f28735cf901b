"""One module per `graspclip` sub-command: NAME, HELP, configure(parser), run(args).

Handlers import the library lazily so that `graspclip --help` does not load torch.
"""

COMMAND_MODULES = ("data", "train", "eval", "predict", "benchmark", "sim", "serve", "annotate", "export")
