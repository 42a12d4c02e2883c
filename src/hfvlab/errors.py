"""Exception types for invalid user input.

Every error a user can cause with a file, a name or a number derives from :class:`InputError`; its
message names the field and the accepted range. The command line turns these into a one-line
message and exit status 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Invalid user input: the message names the field and the accepted range or values."""


USER_ERRORS: tuple[type[BaseException], ...] = (InputError,)
