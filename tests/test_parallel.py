"""Progress on stderr (parallel.Progress, parallel.Status): shown when asked or when someone reads stderr as it
is written (a terminal, a notebook), silent into a log or a test's capture unless asked."""

import sys

from navservo import parallel
from navservo.parallel import Progress, Status


def test_progress_and_status_are_silent_into_a_capture_and_shown_when_asked(capsys):
    assert not parallel.interactive()                  # pytest's capture is neither a terminal nor a notebook
    Progress("job", 10)(10)
    Status("job")("a step")
    assert capsys.readouterr().err == ""
    bar = Progress("job", 10, True)
    for _ in range(10):
        bar(1)
    status = Status("job", True)
    status("the first step")
    status("the second step")
    status.clear()
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "job [###                           ] 1/10" and err[9].endswith("] 10/10") and len(err) == 12
    assert err[10:] == ["job: the first step ...", "job: the second step ..."]


def test_on_a_terminal_a_status_is_one_line_redrawn_and_erased(capsys, monkeypatch):
    monkeypatch.setattr(parallel, "interactive", lambda: True)
    status = Status("verify")
    status("5. compiled phi " + "x" * 500)
    status.clear()
    err = capsys.readouterr().err
    assert err.startswith("\rverify: 5. compiled phi x") and err.endswith("\x1b[K\r\x1b[K") and "\n" not in err
    assert len(err.split("\x1b[K")[0]) <= 200                                  # cut to the terminal's width


def test_a_notebook_s_stderr_counts_as_read_as_written(monkeypatch):
    OutStream = type("OutStream", (), {"__module__": "ipykernel.iostream", "isatty": lambda self: False})
    monkeypatch.setattr(sys, "stderr", OutStream())
    assert parallel.interactive() and Progress("job", 1).show and Status("job").show
