"""Progress on stderr (tqdm): redrawn in a terminal, plain lines at most every LOG_EVERY_S in a
log, nothing with --quiet; for sweeps, eyelens fit and eyelens paper."""
from __future__ import annotations

import io
import time

import pytest

from _sweeps import ROOT, _sweep, fake_case, run_sweep
from eyelens import cli, progress
from eyelens.sweep import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _steps(stream, n=30, pause=0.01):
    p = Progress(n, 5, stream=stream)
    for i in range(n - 5):
        time.sleep(pause)
        p.update(ok=i != 3)
        p.draw()
    p.close()
    return stream.getvalue()


def test_a_terminal_gets_the_bar_redrawn_in_place():
    text = _steps(Terminal())
    draws = text.count("\r")
    # 25 steps 10 ms apart over >= 0.25 s: tqdm's 0.1 s interval allows 2..~5 redraws
    # (plus the first and the last); never one per step.
    assert 3 <= draws < 25, text
    assert text.endswith("\n") and "30/30" in text and "5 earlier, 1 failed" in text


def test_a_log_gets_plain_lines_without_carriage_returns(monkeypatch):
    text = _steps(io.StringIO())
    assert "\r" not in text
    assert text.splitlines()[-1].startswith("sweep: 100%") and "30/30" in text
    # 0.25 s is far below LOG_EVERY_S: the first line and the last only
    assert len(text.splitlines()) == 2, text
    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.05)
    assert len(_steps(io.StringIO()).splitlines()) >= 4  # the interval is what bounds the lines


def test_a_notebook_stream_counts_as_redrawing():
    Stream = type("OutStream", (io.StringIO,), {"__module__": "ipykernel.iostream"})
    assert progress.redraws(Stream()) and progress.redraws(Terminal()) and not progress.redraws(io.StringIO())


def test_disabled_shows_nothing():
    s = io.StringIO()
    p = Progress(3, 0, stream=s, enabled=False)
    p.update(True)
    p.draw()
    p.close()
    assert s.getvalue() == ""


def test_a_sweep_reports_on_stderr_in_lines(tmp_path, capsys):
    run_sweep(_sweep(4), tmp_path / "o", case_fn=fake_case, workers=0)
    err = capsys.readouterr().err  # captured: not a terminal
    assert "\r" not in err and err.splitlines()[-1].startswith("sweep: 100%") and "4/4" in err


RIGID_SWEEP = ROOT / "scenes" / "sweeps" / "rigid_E_lens.toml"
CATALOGUE = ROOT / "scenes" / "catalogues" / "paper_and_custom.toml"


@pytest.mark.parametrize("quiet", [False, True])
def test_the_commands_are_silent_with_quiet(tmp_path, capsys, quiet):
    q = ["--quiet"] if quiet else []
    runs = {
        "sweep": ["sweep", str(RIGID_SWEEP), "--out", str(tmp_path / "s"), "--workers", "0", *q],
        "fit": ["fit", "--eye", "average", "--lenses", str(CATALOGUE), "--set", "eye.model=rigid",
                "--out", str(tmp_path / "f"), "--workers", "0", *q],
        "paper": ["paper", "--only", "geometry", "--workers", "1", "--out", str(tmp_path / "p"), *q],
    }
    for name, argv in runs.items():
        assert cli.main(argv) == 0
        err = capsys.readouterr().err
        if quiet:  # the paper's closing line (how many statements agree) is its result
            assert err == "" or (name == "paper" and err.startswith("eyelens paper:") and err.count("\n") == 1), (name, err)
        else:
            assert "\r" not in err, name
            bar = {"sweep": "sweep: 100%", "fit": "sweep: 100%", "paper": "paper: 100%"}[name]
            assert any(line.startswith(bar) for line in err.splitlines()), (name, err)
