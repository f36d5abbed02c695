"""SIGTERM as Ctrl-C (runtime/interrupt.py): it raises KeyboardInterrupt, and a loop whose
interrupt an executor's callback swallowed still stops at its next check."""

import os
import signal

import pytest

from mav_replan_ros.runtime import interrupt


def test_sigterm_raises_and_is_remembered_for_the_next_check():
    with interrupt.sigterm_as_interrupt():
        interrupt.check()  # nothing came yet
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)  # (its handler runs as the call returns)
        with pytest.raises(KeyboardInterrupt):  # as if a callback had swallowed the first
            interrupt.check()
    interrupt.check()  # over after the block, and the old handler is back
    assert signal.getsignal(signal.SIGTERM) is not interrupt._terminated
