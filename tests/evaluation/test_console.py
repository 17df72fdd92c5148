"""What ``rcr-sumo run`` writes where: progress on stderr, the result table on stdout."""

from __future__ import annotations

from rcr_sumo.evaluation.episode import print_progress


def test_run_progress_goes_to_stderr_and_leaves_stdout_to_the_result(capsys):
    for t_s in (0.0, 10.0, 11.0):
        print_progress(t_s, 42.0, 1, "")
    print_progress(12.3, 0.4, 2, "goal reached")
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    # not a terminal: one line per 10 simulated s, and the last one
    assert len(lines) == 3 and lines[0].startswith("t =    0.0 s   to goal   42.0 m")
    assert lines[-1].endswith("relaxations 2   -> goal reached")
