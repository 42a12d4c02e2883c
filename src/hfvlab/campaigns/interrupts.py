"""What Ctrl-C (SIGINT) does to a command: one line, quickly, and never a cut shutdown.

Python's own handler raises ``KeyboardInterrupt`` wherever the main thread is, also inside a library's finaliser
(which prints it as a traceback and goes on) or half-way through closing a Dask client (whose finaliser then waits
60 s). :data:`INTERRUPTS` raises it once, where the command can handle it, and only counts what comes after.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

from .. import _interrupted_at_launch

__all__ = ["Interrupts", "INTERRUPTS"]


class Interrupts:
    """How Ctrl-C (SIGINT) reaches a command and its campaigns in the main thread.

    Inside :meth:`held` the first Ctrl-C raises ``KeyboardInterrupt`` as Python's own handler does (a campaign stops;
    the parts written stay, and a rerun resumes). A Ctrl-C is only counted, not raised, once an interruption is being
    handled (:meth:`stopping`: its clean-up is not cut), once a campaign is complete (:meth:`complete`: its last part
    is written, there is nothing left to interrupt) and while a close waits (:meth:`hurried_by`: the Ctrl-C makes it
    hurry instead). So a client is never cut half-way through its close, and no ``KeyboardInterrupt`` lands in a
    library's finaliser. The handler is installed only in the main thread, over Python's default one; elsewhere (a
    notebook's own handler, a thread) nothing changes.

    Attributes
    ----------
    completed : bool
        The campaign of the current block is complete.
    hits : int
        Ctrl-C counted (not raised) since the outermost block began.
    late : int
        Of those, received once a campaign was complete.
    """

    def __init__(self) -> None:
        self.completed = False
        self.hits = 0
        self.late = 0
        self._stopping = False
        self._stack: list[tuple[bool, bool]] = []  # (completed, keep) at the entry of each block
        self._hurry: list[Callable[[], None]] = []
        self._previous: Any = None
        self._finished: int | None = None

    @property
    def quiet(self) -> bool:
        """A Ctrl-C is counted, not raised."""
        return self.completed or self._stopping or bool(self._hurry)

    def _handler(self, signum: int, frame: Any) -> None:
        if not self.quiet:
            raise KeyboardInterrupt
        self.hits += 1
        self.late += int(self.completed)
        for hurry in list(self._hurry):
            with contextlib.suppress(Exception):
                hurry()

    def complete(self) -> None:
        """The current block's campaign is complete: until the block ends a Ctrl-C is counted in :attr:`late`."""
        self.completed = True

    def finish(self, status: int) -> None:
        """The command (a whole process) is done and has said so: a Ctrl-C from now on, while the interpreter shuts
        down (a library's exit handlers, which print a ``KeyboardInterrupt`` as a traceback), is ignored, and the
        process ends with ``status``.

        A handler of Python's would not do: the interpreter restores the default action before it ends, and a
        Ctrl-C in that last moment would kill the process (status -2) after it said it completed.

        Parameters
        ----------
        status : int
            The command's exit status.
        """
        import signal
        import sys
        import threading

        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            self._finished = status

    def stopping(self) -> None:
        """An interruption is being handled: a further Ctrl-C does not cut its clean-up (until the outermost block
        ends)."""
        self._stopping = True

    @contextlib.contextmanager
    def hurried_by(self, hurry: Callable[[], None]) -> Iterator[None]:
        """Inside the block a Ctrl-C calls ``hurry()`` (which makes what the block waits for end sooner: the workers
        killed rather than waited for) and raises nothing.

        Parameters
        ----------
        hurry : callable
            Called from the signal handler (in the main thread, between two bytecodes): quick, and raising nothing;
            called at once when a Ctrl-C was counted before the block.
        """
        self._hurry.append(hurry)
        try:
            if self.hits:
                with contextlib.suppress(Exception):
                    hurry()
            yield
        finally:
            self._hurry.remove(hurry)

    @contextlib.contextmanager
    def held(self, keep: bool = False) -> Iterator[Interrupts]:
        """Hold the policy for the block; the outermost block installs the handler and resets the counters.

        Parameters
        ----------
        keep : bool
            A campaign completed in an inner block (:func:`hfvlab.campaigns.run.run_campaign`) stays complete in
            this one (a command that reports it after the run), and after it until the outermost block ends (the
            command's own return and finish); otherwise the state of the block's start comes back when an inner
            block ends.

        Yields
        ------
        Interrupts
            This object.
        """
        import signal
        import threading

        outermost = not self._stack
        mine = (outermost and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) in (signal.default_int_handler, _interrupted_at_launch))  # fmt: skip
        if outermost:
            self.completed = self._stopping = False
            self.hits = self.late = 0
        self._stack.append((self.completed, keep))
        if mine:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        try:
            yield self
        finally:
            completed, kept = self._stack.pop()
            # a block that keeps a completed campaign is a command reporting it: complete until the command's
            # outermost block ends (else a Ctrl-C between its result line and the process's finish interrupted it)
            if not (self.completed and (kept or (self._stack and self._stack[-1][1]))):
                self.completed = completed
            if mine and self._finished is None:
                signal.signal(signal.SIGINT, self._previous)
            if outermost:
                self.completed = self._stopping = False


INTERRUPTS = Interrupts()
"""The policy of this process (:class:`Interrupts`): the command line holds it for a command, a campaign for its run."""
