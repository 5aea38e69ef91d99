"""Progress bars (tqdm), off unless asked for; one place so every stage looks the same."""

from __future__ import annotations


def progress_bar(iterable=None, *, total=None, desc=None, enabled=False, unit="it"):
    """A tqdm bar when ``enabled``, else a silent stand-in with the same interface."""
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, disable=not enabled, unit=unit, leave=False)
