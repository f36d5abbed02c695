"""Request objects that act inside the real solver child while it unpickles them, for
test_solver_process: what a C library printing, or a solve raising an awkward exception, does there.
The child imports this module by name, so the tests put test/ on its PYTHONPATH."""

import ctypes
import os
import threading


class NativeNoise:
    """Unpickles in the child as ``fault``, after C stdio and a raw write put ``text`` on fd 1."""

    def __init__(self, fault, text: bytes):
        self.fault, self.text = fault, text

    def __reduce__(self):
        return (_print_natively, (self.fault, self.text))


def _print_natively(fault, text: bytes):
    libc = ctypes.CDLL(None)
    libc.puts(text)
    libc.fflush(None)
    os.write(1, text)
    return fault


class TwoPartError(Exception):
    """Pickles but does not unpickle: BaseException re-creates it from its one-string args."""

    def __init__(self, what: str, why: str):
        super().__init__(f"{what}: {why}")


class Raises:
    """Unpickles in the child by raising: 'unreadable' -> a TwoPartError; 'unsendable' -> an
    exception that holds a lock, so it does not even pickle."""

    def __init__(self, how: str):
        self.how = how

    def __reduce__(self):
        return (_raise, (self.how,))


def _raise(how: str):
    if how == "unreadable":
        raise TwoPartError("solver", "gave up")
    exc = RuntimeError("holds a lock")
    exc.lock = threading.Lock()  # type: ignore[attr-defined]
    raise exc
