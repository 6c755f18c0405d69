"""The one exception type reglab raises for bad input.

Every package (analysis, controllers, labs) raises ``ReglabError`` or a subclass
for input a user can fix; the CLI turns it into a one-line message and exit
status 2.  Anything else escaping is a bug in reglab.  It lives in ``analysis``
because that is the package every other one already depends on.
"""

from __future__ import annotations

__all__ = ["ReglabError"]


class ReglabError(ValueError):
    """Bad input: the message names what is wrong and what is accepted."""
