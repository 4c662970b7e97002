"""The `rrcc` command interrupted while it loads MuJoCo, dm-control and numba: a quiet exit;
and the commands that need none of them load none of them."""

import signal
import subprocess
import sys
import time

import pytest

COMMAND = [sys.executable, "-m", "rrcc", "demo", "arm3", "--decisions", "2"]  # loads MuJoCo and numba


@pytest.fixture(scope="module")
def whole_output():
    """What the command prints when nothing interrupts it."""
    return subprocess.run(COMMAND, capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("delay", [0.5, 1.0, 2.0])  # past Python's own start-up, into the imports
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_during_start_up_exits_without_a_traceback(delay, signum, whole_output):
    proc = subprocess.Popen(COMMAND, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    if proc.returncode == -signum:
        # The signal came after the command's work, while the interpreter shut down: CPython
        # has put the default handlers back by then, so the signal ends the process as it is
        # (-signum), with everything printed.
        assert out == whole_output
    else:
        assert proc.returncode in (0, 130), err  # 0: it had finished before the signal came


def test_import_rrcc_loads_neither_mujoco_nor_numba():
    code = "import sys, rrcc; print(sorted(m for m in ('mujoco', 'numba', 'dm_control') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


WRAPPED = """
import builtins, sys
import rrcc.__main__ as entry
real = builtins.__import__

def failing(name, *args, **kwargs):
    if name == {target!r}:
        if {interrupted}:
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as err:
                raise {kind}("as a library wraps it") from err
        raise {kind}("as a library wraps it")
    return real(name, *args, **kwargs)

builtins.__import__ = failing
if {entry}:
    sys.exit(entry.main())
from rrcc import cli  # light: the command's module and numpy come with the command
sys.exit(cli.main(["demo", "arm3"]))
"""


@pytest.mark.parametrize("entry", [True, False], ids=["entry point", "command module"])
@pytest.mark.parametrize(
    ("kind", "interrupted", "code"),
    [("RuntimeError", True, 130), ("ImportError", True, 130), ("RuntimeError", False, 1)],
)
def test_an_interrupt_that_a_library_wrapped_still_exits_quietly(kind, interrupted, code, entry):
    """A KeyboardInterrupt that an import turned into another exception (numba's class
    bodies raise RuntimeError from it, MuJoCo's initialisation ImportError) is still an
    interrupt; the same exception without that cause is a bug and keeps its traceback."""
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            WRAPPED.format(kind=kind, interrupted=interrupted, entry=entry, target="rrcc.cli" if entry else "numpy"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == code, done.stderr
    if code == 130:
        assert done.stderr.strip() == "rrcc: interrupted while starting"
    else:
        assert "Traceback" in done.stderr and "as a library wraps it" in done.stderr


LIGHT = ("numba", "rerun", "ray", "matplotlib", "mujoco", "dm_control", "rrcc.runs.train", "rrcc.agent.actor")
COMMANDS = [
    "check",
    "demo",
    "render",
    "train",
    "eval",
    "sweep",
    "sweep-plot",
    "compare",
    "plot-q",
    "plot-path",
    "review",
]


@pytest.mark.parametrize(
    "argv", [["--help"], ["tasks"], ["make-arm", "--links", "3"], *([c, "--help"] for c in COMMANDS)]
)
def test_help_and_listings_load_nothing_heavy(argv):
    """``rrcc --help``, ``rrcc tasks`` and every command's ``--help`` answer from the parser
    alone: none of the heavy libraries nor the training modules is imported."""
    code = (
        "import sys, contextlib, io, rrcc.cli\n"
        f"LIGHT = {LIGHT!r}\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "    try:\n"
        f"        code = rrcc.cli.main({argv!r})\n"
        "    except SystemExit as exit:\n"
        "        code = exit.code\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in LIGHT or m in LIGHT)\n"
        "print(code, out.getvalue() != '', heavy)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.split(" ", 2) == ["0", "True", "[]\n"], done.stdout + done.stderr
