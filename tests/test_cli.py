import subprocess
import sys

import pytest

from graspclip.cli import main
from graspclip.commands import COMMAND_MODULES

ISSUE_COMMANDS = {"data", "train", "eval", "predict", "benchmark", "sim", "serve"}


def test_every_issue_command_is_registered():
    assert ISSUE_COMMANDS <= set(COMMAND_MODULES)


@pytest.mark.parametrize("module", COMMAND_MODULES)
def test_subcommand_help(module, capsys):
    import importlib

    name = importlib.import_module(f"graspclip.commands.{module}").NAME  # second_look's is second-look
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert "usage: graspclip" in capsys.readouterr().out


def test_top_level_help_lists_commands(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ISSUE_COMMANDS)


@pytest.mark.parametrize("argv", [["predict", "--no-such-flag"], ["no-such-command"]])
def test_usage_errors_are_one_line_and_nonzero(argv):
    # A real process: the user sees one line on stderr, no traceback, and a non-zero status.
    proc = subprocess.run([sys.executable, "-m", "graspclip.cli", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and proc.stderr.startswith("graspclip")


def test_verbose_shows_traceback(monkeypatch, capsys):
    import graspclip.commands.train as train_cmd
    from graspclip.errors import GraspclipError

    def boom(args):
        raise GraspclipError("bad config")

    monkeypatch.setattr(train_cmd, "run", boom)
    assert main(["train"]) == 1
    err = capsys.readouterr().err
    assert err.strip() == "graspclip: error: bad config"
    assert main(["--verbose", "train"]) == 1
    assert "Traceback" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [[], ["train", "--help"], ["benchmark", "--help"], ["eval", "--help"]])
def test_help_does_not_load_torch(argv):
    # graspclip train's options come from TrainConfig: building them must not load the training loop.
    code = ("import sys\nfrom graspclip.cli import build_parser\ntry:\n    build_parser().parse_args(sys.argv[1:])\n"
            "except SystemExit:\n    pass\nprint('torch' in sys.modules, file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
    assert proc.stderr.strip().splitlines()[-1] == "False"


def test_python_m_graspclip_is_the_command_torchrun_starts():
    # `torchrun -m graspclip train ...` runs graspclip/__main__.py, above the layers (train may not import cli).
    proc = subprocess.run([sys.executable, "-m", "graspclip", "train", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "usage: graspclip train" in proc.stdout
    old = subprocess.run([sys.executable, "-m", "graspclip.train"], capture_output=True, text=True)
    assert old.returncode == 1 and "python -m graspclip train" in old.stderr
