"""The ``robocal`` console entry point: signals, broken pipes and exit status, from the first
instruction on.

This module imports only the standard library; it installs its signal handlers, then imports
:mod:`robocal.cli` (numpy, Pinocchio...) and calls ``robocal.cli.main(argv)``.

Exit status:

* 0: done; also when the reader of stdout goes away (``robocal robots | head -1``): the rest of the
  output is dropped without a message (stdout is pointed at ``os.devnull`` so that the final flush
  cannot fail again);
* 1: internal error (a bug): one line ``robocal: internal error: ...; please report it at
  the robocal issue tracker ...``; the traceback only with ``--debug``;
* 2: bad input (a :class:`~robocal.errors.RobocalError`, printed by the CLI as one line), or a
  machine that refuses a read or write (full disk, read-only folder, no permission: an
  :class:`OSError` of :data:`_ENVIRONMENT_ERRNOS`);
* 130: interrupted: Ctrl-C (SIGINT), ``kill`` (SIGTERM) or a closed terminal (SIGHUP). One line
  ``robocal: interrupted``, no traceback.

Signals: while robocal's modules are being imported nothing needs cleaning up, and a signal ends the
process at once (exit 130). Once a command runs, SIGINT raises :class:`KeyboardInterrupt` and
SIGTERM/SIGHUP raise :class:`Terminated` (a KeyboardInterrupt), so ``finally`` blocks, context
managers and :mod:`atexit` handlers run: a live meshcat server is closed, an interrupted plan is
written beside the complete one. Code that holds a resource may also call :func:`on_shutdown`. A
second signal during that cleanup runs the remaining :func:`on_shutdown` callbacks and exits 130.

``--debug`` anywhere before a ``--`` is taken by the launcher and not passed to the CLI.
"""

import errno
import os
import signal
import sys

ISSUE_TRACKER = "the robocal issue tracker, with the command line and the files it read"  # no URL yet
EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

# the machine, not robocal: a full disk, a read-only or vanished folder, no permission
_ENVIRONMENT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EACCES, errno.EPERM,
                       errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.EMFILE}
_callbacks: list = []
_state = {"phase": "import", "signalled": 0}


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when robocal receives SIGTERM or SIGHUP while a command runs."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"signal {signum}")


def on_shutdown(callback) -> None:
    """Run ``callback()`` when the command ends, however it ends (last registered, first run)."""
    _callbacks.append(callback)


def _run_callbacks() -> None:
    while _callbacks:
        callback = _callbacks.pop()
        try:
            callback()
        except Exception:  # a failing cleanup must not hide the others
            pass


def _quit_now() -> None:
    try:
        os.write(2, b"robocal: interrupted\n")
    except OSError:
        pass
    os._exit(EXIT_INTERRUPTED)


def _handler(signum, frame):
    _state["signalled"] += 1
    if _state["phase"] == "import":
        _quit_now()
    if _state["signalled"] > 1 or _state["phase"] == "cleanup":
        _run_callbacks()
        _quit_now()
    _state["phase"] = "cleanup"
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """SIGINT, SIGTERM and SIGHUP as described in the module docstring (main thread only)."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            try:
                signal.signal(signum, _handler)
            except (ValueError, OSError):  # not the main thread, or not allowed here
                pass


def _split_debug(argv: list) -> tuple[list, bool]:
    if "--" in argv:
        k = argv.index("--")
        head, tail = argv[:k], argv[k:]
    else:
        head, tail = argv, []
    debug = "--debug" in head
    return [a for a in head if a != "--debug"] + tail, debug


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def _default_command(argv: list) -> int:
    from .cli import main as cli_main

    _state["phase"] = "run"
    return cli_main(argv)


def main(argv: list | None = None, command=None) -> int:
    """Run ``command(argv)`` (default: ``robocal.cli.main``) and return the exit status.

    Args:
        argv: the arguments after the program name; default ``sys.argv[1:]``.
        command: a callable taking argv and returning an int; tests pass their own.
    """
    install_signal_handlers()
    argv, debug = _split_debug(list(sys.argv[1:] if argv is None else argv))
    if command is not None:
        _state["phase"] = "run"
    else:
        command = _default_command
    status = EXIT_INTERNAL
    try:
        status = int(command(argv) or 0)
        if sys.stdout is not None:
            sys.stdout.flush()  # a closed pipe shows here, inside the try
    except BrokenPipeError:
        _silence_stdout()
        status = EXIT_OK
    except KeyboardInterrupt:  # also Terminated
        print("robocal: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    except SystemExit as exc:  # argparse: --help (0) and usage errors (2)
        code = exc.code
        if isinstance(code, str):
            print(code, file=sys.stderr)
        status = code if isinstance(code, int) else (0 if code is None else EXIT_BAD_INPUT)
    except Exception as exc:
        import traceback

        from .errors import RobocalError

        if _state["signalled"] and not isinstance(exc, RobocalError):
            # the signal's KeyboardInterrupt, turned into another error by the code it hit
            # (e.g. a compiled module being imported reports "ImportError: initialization
            # failed"): the command was interrupted, it did not fail
            if debug:
                traceback.print_exc()
            print("robocal: interrupted", file=sys.stderr)
            status = EXIT_INTERRUPTED
        elif isinstance(exc, RobocalError):  # a command that let one through
            print(f"robocal: error: {exc}", file=sys.stderr)
            status = EXIT_BAD_INPUT
        elif isinstance(exc, OSError) and exc.errno in _ENVIRONMENT_ERRNOS:
            if debug:
                traceback.print_exc()
            where = f": {exc.filename}" if exc.filename else " (standard output or a file)"
            print(f"robocal: error: cannot write or read{where}: {exc.strerror}", file=sys.stderr)
            status = EXIT_BAD_INPUT
        else:
            if debug:
                traceback.print_exc()
            where = traceback.extract_tb(exc.__traceback__)[-1:]
            at = f" at {os.path.basename(where[0].filename)}:{where[0].lineno}" if where else ""
            print(f"robocal: internal error: {type(exc).__name__}: {exc}{at}; please report it at "
                  f"{ISSUE_TRACKER}"
                  + ("" if debug else "; rerun with --debug for the traceback"), file=sys.stderr)
            status = EXIT_INTERNAL
    finally:
        _state["phase"] = "cleanup"
        _run_callbacks()
    return status


def run() -> None:
    """Console-script entry: ``sys.exit(main())``, with a broken pipe at exit also silenced."""
    from ._cpus import cap_blas_threads

    cap_blas_threads()  # before numpy: a thread per granted core, not per host core
    status = main()
    for name in ("SIGINT", "SIGHUP"):  # the work is done: a late signal must not change the status
        signum = getattr(signal, name, None)
        if signum is not None:
            try:
                signal.signal(signum, signal.SIG_IGN)
            except (ValueError, OSError):
                pass
    try:
        if sys.stdout is not None:
            sys.stdout.flush()
    except (OSError, ValueError):
        _silence_stdout()
    _forget_unhandled_interrupt()
    sys.exit(status)


def _forget_unhandled_interrupt() -> None:
    """Clear CPython's record of an unhandled KeyboardInterrupt.

    When SIGINT lands while a compiled module runs Python code through ``PyRun_String`` (as
    some do while they are imported), CPython notes an unhandled KeyboardInterrupt even though
    :func:`main` caught it, and at exit kills its own process with SIGINT: the exit status is
    then -2, not 130. Running an empty statement through the same C function clears the note.
    """
    try:
        import ctypes

        ctypes.pythonapi.PyRun_SimpleString(b"")
    except Exception:  # not CPython, or no ctypes: nothing to clear
        pass
