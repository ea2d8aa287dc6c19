"""Run the ``bridges`` command in the test's own process, as a child process would see it.

A child process pays the import of Python, numpy and numba (seconds) before its first line;
``bridges.cli.main`` in this process pays nothing. ``run_cli`` returns what
``subprocess.run(..., capture_output=True, text=True)`` would: the exit status (argparse's
``SystemExit`` included), standard output and standard error, with every warning the command
raised written to standard error as Python writes it, under Python's default filters, not
pytest's (a warning is a line a test of "one line on failure" must see). What needs a
separate process (signals, pipes, ``-o -``, a real exit status) stays in a subprocess.
"""

import contextlib
import io
import os
import warnings
from dataclasses import dataclass

from bridges.cli import main

# What a fresh interpreter without -W or -X dev ignores; every other warning prints once.
_IGNORED_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                       ResourceWarning)


@dataclass
class Completed:
    args: list[str]
    returncode: int
    stdout: str
    stderr: str


def run_cli(*args, cwd=None) -> Completed:
    argv = [str(arg) for arg in args]
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", newline="", write_through=True)
    err = io.StringIO()
    previous = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with warnings.catch_warnings(record=True) as caught, \
                contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            warnings.resetwarnings()
            warnings.simplefilter("default")
            for category in _IGNORED_BY_DEFAULT:
                warnings.simplefilter("ignore", category)
            try:
                status = main(argv)
            except SystemExit as exit_:
                code = exit_.code
                status = 0 if code is None else code if isinstance(code, int) else 1
                if not isinstance(code, int | None):
                    print(code, file=err)
    finally:
        os.chdir(previous)
    for warning in caught:
        err.write(warnings.formatwarning(warning.message, warning.category, warning.filename,
                                         warning.lineno, warning.line))
    out.flush()
    return Completed(argv, status, out.buffer.getvalue().decode("utf-8"), err.getvalue())
