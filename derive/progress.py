"""Stage lines of a long derivation (a general 6R chain takes minutes): nothing, until a caller says where they go
(the runtime's on-demand derivation prints them under its "deriving ..." line)."""
from __future__ import annotations

import contextlib
from typing import Callable, Iterator

_sinks: list[Callable[[str], None]] = []


def report(stage: str) -> None:
    """One line naming the stage that starts now."""
    if _sinks:
        _sinks[-1](stage)


@contextlib.contextmanager
def reporting(sink: Callable[[str], None]) -> Iterator[None]:
    _sinks.append(sink)
    try:
        yield
    finally:
        _sinks.pop()
