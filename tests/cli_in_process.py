"""The ``armocap`` command run in the test's own process: the same entry point as
``python -m armocap`` (armocap.cli.main: argument parsing, error lines, exit statuses),
without a new interpreter's start and imports (1-1.5 s of CPU a call).

For tests whose subject is a command's result, not the process: those that are about
the process itself (signals, pipes, terminals, what is imported) run it as one."""

import subprocess
import sys
import warnings

from click.testing import CliRunner


def _print_warning(message, category, filename, lineno, file=None, line=None):
    """As Python prints a warning: on sys.stderr (the captured one while a command runs)."""
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def armocap_in_process(*args) -> subprocess.CompletedProcess:
    """Run ``armocap ARGS`` here; (returncode, stdout, stderr) as subprocess.run gives them
    with ``capture_output=True, text=True``."""
    from armocap import cli

    argv = ["armocap", *map(str, args)]
    saved = sys.argv
    with CliRunner().isolation() as (out, err, _), warnings.catch_warnings():
        # warnings printed on stderr as a fresh interpreter prints them (Python's default
        # filters), not collected by pytest: a test of "one line on stderr" sees them
        warnings.resetwarnings()
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", category)
        warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
        warnings.showwarning = _print_warning
        sys.argv = argv
        try:
            cli.main()
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        finally:
            sys.argv = saved
            sys.stdout.flush()
            sys.stderr.flush()
        stdout, stderr = out.getvalue().decode(), err.getvalue().decode()
    return subprocess.CompletedProcess(argv, code, stdout, stderr)
