"""The Matplotlib style of every figure rwp writes, set from the package.

Figures must not depend on where rwp is run from: Matplotlib reads a ``matplotlibrc`` from
the working directory, from ``$MATPLOTLIBRC`` and from the user's configuration folder, so
the same code gave 850x800 or 935x880 pixel PNGs depending on the folder it ran in.
:func:`context` starts from Matplotlib's built-in defaults (no file is read) and applies
:data:`RC`; every figure rwp makes and saves is made inside it (:func:`styled`). The
``matplotlibrc`` at the top of the repository holds the same values for interactive use.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from typing import Any, TypeVar, cast

#: Pixels per inch of every figure file.
DPI = 110
#: Font size in points of the smallest text of a report figure (legends, annotations): at
#: :data:`DPI` 8 pt are 12 px, so text stays at least 9 px down to 75 % of a figure's width.
TEXT_PT = 8.0
#: Width in pixels of the report's text column at a 1400 px window: a figure at most this
#: wide (:data:`MAX_WIDTH_INCHES`) is shown at its full pixel width.
REPORT_COLUMN_PX = 1100
MAX_WIDTH_INCHES = REPORT_COLUMN_PX / DPI

#: rcParams of rwp's figures, on top of Matplotlib's built-in defaults.
RC: dict[str, Any] = {
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "svg.hashsalt": "rwp",
    "svg.fonttype": "none",
}

F = TypeVar("F", bound=Callable[..., Any])


@contextlib.contextmanager
def context() -> Iterator[None]:
    """Within: Matplotlib's built-in defaults plus :data:`RC`, whatever files or environment
    say; the caller's rcParams are restored on exit."""
    import matplotlib

    with matplotlib.rc_context():
        matplotlib.rcdefaults()  # keeps the backend
        cast(Any, matplotlib.rcParams).update(RC)
        yield


def styled(func: F) -> F:
    """Decorate ``func`` to run inside :func:`context`."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with context():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
