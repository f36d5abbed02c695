"""A node process's stderr passes through the launcher and its last words name its failure."""

import sys

from mav_replan_ros.ros.launch.stderr_tail import last_words, with_stderr_tail

CRASH = """
import sys
print('[INFO] [1.0] [mav_scene]: plan 3 drawn', file=sys.stderr)
def on_state():
    raise ValueError('negative time')
on_state()
"""


def test_a_crashed_childs_last_words_are_its_exception_and_its_log_passes_through(capfd):
    p = with_stderr_tail([sys.executable, "-c", CRASH], env=None)
    assert p.wait(timeout=30) == 1
    assert last_words(p) == " (its last words: ValueError: negative time)"
    err = capfd.readouterr().err
    assert "[mav_scene]: plan 3 drawn" in err and "Traceback (most recent call last)" in err


def test_a_child_that_said_only_log_lines_has_no_last_words():
    p = with_stderr_tail([sys.executable, "-c", "import sys; print('[WARN] [1.0] [x]: late', file=sys.stderr)"], None)
    assert p.wait(timeout=30) == 0
    assert last_words(p) == ""


def test_a_process_started_elsewhere_has_no_last_words():
    import subprocess

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait(timeout=30)
    assert last_words(p) == ""
