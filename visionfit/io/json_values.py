"""Values made fit for JSON: NaN and infinity are not JSON numbers, so they become null."""

from __future__ import annotations

import math


def json_number(value):
    """``value`` if it is a JSON number (an int or a finite float), else None.

    Examples
    --------
    >>> json_number(2.5), json_number(float("nan")), json_number(None)
    (2.5, None, None)
    """
    if isinstance(value, bool) or value is None:
        return None if value is None else value
    if isinstance(value, int):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    return None


def finite(value):
    """``value`` with every non-finite float, at any depth of dicts, lists and tuples, replaced by None.

    Examples
    --------
    >>> finite({"a": [1.0, float("inf")], "b": "text"})
    {'a': [1.0, None], 'b': 'text'}
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value
