"""Progress bars for long commands: one helper, shown only on a terminal.

:func:`progress_bar` wraps tqdm: a bar with count, rate and ETA on stderr when ``enabled``
and stderr is a terminal, and a silent no-op otherwise (``--quiet``, pipes, CI logs, tests)::

    with progress_bar(total=n_episodes, unit="episode", desc="evaluate", enabled=show) as bar:
        for ...:
            ...
            bar.update(1)

:func:`show_progress` is the one rule (``not quiet`` and a terminal); commands pass
``progress=not args.quiet`` to their library functions, which hand it to this helper.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar", "show_progress"]


def show_progress(enabled: bool = True, stream: Any = None) -> bool:
    """True if a bar should be drawn: ``enabled`` and ``stream`` (default stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return bool(enabled) and callable(isatty) and bool(isatty())


def progress_bar(total: int | None = None, desc: str = "", unit: str = "it",
                 enabled: bool = True, **kwargs: Any):
    """A ``tqdm`` bar (a context manager with ``update(n)``), disabled off a terminal."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not show_progress(enabled),
                file=sys.stderr, dynamic_ncols=True, leave=False, **kwargs)
