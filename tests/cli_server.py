"""A CLI runner for the bad-input tables: ``python -m <module> <args>`` without paying the interpreter's start and the
~7–8 s import of torch + torchrl + Hydra for every case (~55 cases, the largest share of ``make test``: 655 -> 468 s).

One server process per pytest worker imports the package's dependencies once (never the entry modules themselves,
and it runs no tensor op: forking after OpenMP work is what hangs a child), then forks a child per request; the
child changes directory, takes the request's environment, redirects fds 1 and 2 to files and runs the entry module
with ``runpy`` as ``python -m`` does (``__main__``, ``sys.argv[0]`` the module's file), exiting with the code
Python would (``SystemExit``'s, 1 and a traceback for an uncaught exception) after the ``atexit`` handlers.
``tests/train/test_bad_input.py::test_the_cli_server_answers_as_a_fresh_interpreter_does`` pins its answers to a
real subprocess's.

Protocol (one JSON object a line): ``{"module", "args", "cwd", "env", "stdout", "stderr"}`` in, ``{"rc": int}`` out.
"""

from __future__ import annotations

import json
import os
import sys


def _child(req: dict) -> None:
    import runpy
    import traceback

    code = 1
    try:
        os.chdir(req["cwd"])
        os.environ.clear()
        os.environ.update(req["env"])
        out = os.open(req["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        err = os.open(req["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(out, 1)
        os.dup2(err, 2)
        sys.argv = [req["module"], *req["args"]]
        sys.path[0] = req["cwd"]  # as ``python -m`` puts the working directory first
        try:
            runpy.run_module(req["module"], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as e:
            if e.code is None:
                code = 0
            elif isinstance(e.code, int):
                code = e.code
            else:
                print(e.code, file=sys.stderr)
                code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
    finally:
        try:  # what an interpreter's exit runs (multiprocessing's finalizers among them), then no return to the loop
            import atexit

            atexit._run_exitfuncs()
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def serve() -> None:
    # the dependencies and the package's library modules; the entry modules (train, evaluate, render...) are left
    # for each child to run fresh, as a new interpreter would
    import hydra  # noqa: F401
    import matplotlib  # noqa: F401
    import torchrl  # noqa: F401

    import smaddpg_trl.checkpoint  # noqa: F401
    import smaddpg_trl.config  # noqa: F401
    import smaddpg_trl.scripted  # noqa: F401
    import smaddpg_trl.trainer  # noqa: F401

    reply = sys.stdout
    sys.stdout = sys.stderr  # nothing but replies on the pipe
    print(json.dumps({"ready": True}), file=reply, flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            _child(req)
        _, status = os.waitpid(pid, 0)
        rc = os.waitstatus_to_exitcode(status)
        print(json.dumps({"rc": rc}), file=reply, flush=True)


if __name__ == "__main__":
    serve()
